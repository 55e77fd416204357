#pragma once

// MAVLink v2 framing, written from the specification (mavlink.io, "Packet
// Serialization"; ../shared/mavlink/README.md): Debian ships no MAVLink
// library, and the generated C headers of the MAVLink project are not
// packaged. Only what retrace's vehicle link needs: unsigned v2 frames,
// CRC-16/MCRF4XX with CRC_EXTRA, payload truncation, 24-bit message ids, and
// a parser that skips v1 frames and resynchronises on garbage.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace retrace::mavlink {

inline constexpr std::uint8_t kMagicV2 = 0xFD;
inline constexpr std::uint8_t kMagicV1 = 0xFE;
inline constexpr std::size_t kHeaderBytesV2 = 10;
inline constexpr std::size_t kChecksumBytes = 2;
inline constexpr std::size_t kSignatureBytes = 13;
inline constexpr std::uint8_t kIncompatSigned = 0x01;
inline constexpr std::size_t kMaxPayloadBytes = 255;
inline constexpr std::size_t kMaxFrameBytes = kHeaderBytesV2 + kMaxPayloadBytes + kChecksumBytes + kSignatureBytes;

// What every message type of messages.h declares about itself.
struct MessageInfo {
  const char* name;
  std::uint32_t id;            // 24 bits
  std::uint8_t crc_extra;      // from the message's definition (crc_extra.tsv)
  std::uint8_t payload_bytes;  // extensions included: what a receiver zero-fills to
};

// The sender and sequence of a frame.
struct FrameHeader {
  std::uint8_t seq = 0;
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
};

// One received frame whose checksum matched: the payload zero-filled to
// the message's full length (a sender drops trailing zeros).
struct Frame {
  FrameHeader header;
  std::uint32_t msgid = 0;
  std::vector<std::uint8_t> payload;
};

// CRC-16/MCRF4XX (X.25 polynomial 0x1021 reflected, initial 0xFFFF, no final
// XOR), the checksum of every MAVLink frame.
class Crc16 {
 public:
  void Add(std::uint8_t byte);
  void Add(const std::uint8_t* bytes, std::size_t size);
  std::uint16_t value() const { return crc_; }

 private:
  std::uint16_t crc_ = 0xFFFF;
};

// A v2 frame of `payload` (info.payload_bytes long, fields in wire order),
// its trailing zeros dropped (never the first byte).
std::vector<std::uint8_t> EncodeFrame(const MessageInfo& info, const FrameHeader& header,
                                      const std::vector<std::uint8_t>& payload);

// The message types the parser accepts: nullptr for an id it does not know
// (its checksum cannot be checked without the CRC_EXTRA).
using MessageLookup = const MessageInfo* (*)(std::uint32_t id);

// What a parser has seen, for a link's diagnostics.
struct ParserCounters {
  std::uint64_t frames = 0;             // accepted
  std::uint64_t bad_checksums = 0;      // a candidate frame whose CRC did not match
  std::uint64_t unknown_messages = 0;   // skipped whole: an id not in the lookup
  std::uint64_t v1_frames = 0;          // MAVLink 1 frames, skipped whole
  std::uint64_t signed_frames = 0;      // signed v2 frames: retrace does not verify signatures, so drops them
  std::uint64_t unsupported_flags = 0;  // incompat flags retrace does not know
  std::uint64_t garbage_bytes = 0;      // bytes outside any frame
};

// Reads frames from a byte stream that may start mid-frame, hold noise, or
// mix v1 and v2. It keeps at most one frame's bytes between calls and never
// reads past what it was given (tested under libFuzzer). Not thread-safe.
class Parser {
 public:
  explicit Parser(MessageLookup lookup);
  // Appends the frames completed by `bytes` to `frames`.
  void Feed(const std::uint8_t* bytes, std::size_t size, std::vector<Frame>* frames);
  const ParserCounters& counters() const { return counters_; }

 private:
  enum class Outcome { kFrame, kSkipFrame, kDropByte, kNeedMore };
  // The candidate frame at pending_[at]: how many bytes it takes.
  Outcome TryV2(std::size_t at, std::size_t* consumed, Frame* frame);
  Outcome TryV1(std::size_t at, std::size_t* consumed);

  MessageLookup lookup_;
  std::vector<std::uint8_t> pending_;
  ParserCounters counters_;
};

}  // namespace retrace::mavlink

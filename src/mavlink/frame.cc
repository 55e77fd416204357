#include "retrace/mavlink/frame.h"

#include <algorithm>

namespace retrace::mavlink {
namespace {

constexpr std::size_t kHeaderBytesV1 = 6;

std::uint16_t ReadLe16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

// The checksum of a frame: every byte after the magic up to the payload's
// end, then the message's CRC_EXTRA.
std::uint16_t FrameChecksum(const std::uint8_t* after_magic, std::size_t size, std::uint8_t crc_extra) {
  Crc16 crc;
  crc.Add(after_magic, size);
  crc.Add(crc_extra);
  return crc.value();
}

}  // namespace

void Crc16::Add(std::uint8_t byte) {
  // The MCRF4XX update as the MAVLink specification writes it (checksum.h).
  std::uint8_t t = byte ^ static_cast<std::uint8_t>(crc_ & 0xFF);
  t ^= static_cast<std::uint8_t>(t << 4);
  crc_ = static_cast<std::uint16_t>((crc_ >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4));
}

void Crc16::Add(const std::uint8_t* bytes, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) Add(bytes[i]);
}

std::vector<std::uint8_t> EncodeFrame(const MessageInfo& info, const FrameHeader& header,
                                      const std::vector<std::uint8_t>& payload) {
  std::size_t length = std::min<std::size_t>(payload.size(), info.payload_bytes);
  while (length > 1 && payload[length - 1] == 0) --length;  // the first byte always stays
  if (length == 0) length = 1;
  std::vector<std::uint8_t> frame = {kMagicV2,
                                     static_cast<std::uint8_t>(length),
                                     0,  // incompat flags: unsigned
                                     0,  // compat flags
                                     header.seq,
                                     header.sysid,
                                     header.compid,
                                     static_cast<std::uint8_t>(info.id & 0xFF),
                                     static_cast<std::uint8_t>((info.id >> 8) & 0xFF),
                                     static_cast<std::uint8_t>((info.id >> 16) & 0xFF)};
  for (std::size_t i = 0; i < length; ++i) frame.push_back(i < payload.size() ? payload[i] : 0);
  const std::uint16_t crc = FrameChecksum(frame.data() + 1, frame.size() - 1, info.crc_extra);
  frame.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  frame.push_back(static_cast<std::uint8_t>(crc >> 8));
  return frame;
}

Parser::Parser(MessageLookup lookup) : lookup_(lookup) {}

void Parser::Feed(const std::uint8_t* bytes, std::size_t size, std::vector<Frame>* frames) {
  pending_.insert(pending_.end(), bytes, bytes + size);
  std::size_t at = 0;
  while (at < pending_.size()) {
    const std::uint8_t magic = pending_[at];
    if (magic != kMagicV2 && magic != kMagicV1) {
      ++counters_.garbage_bytes;
      ++at;
      continue;
    }
    std::size_t consumed = 0;
    Frame frame;
    const Outcome outcome = magic == kMagicV2 ? TryV2(at, &consumed, &frame) : TryV1(at, &consumed);
    if (outcome == Outcome::kNeedMore) break;
    if (outcome == Outcome::kDropByte) {
      ++counters_.garbage_bytes;
      ++at;
      continue;
    }
    if (outcome == Outcome::kFrame) {
      ++counters_.frames;
      frames->push_back(std::move(frame));
    }
    at += consumed;
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(at));
}

Parser::Outcome Parser::TryV2(std::size_t at, std::size_t* consumed, Frame* frame) {
  const std::uint8_t* p = pending_.data() + at;
  const std::size_t available = pending_.size() - at;
  if (available < 3) return Outcome::kNeedMore;
  const std::uint8_t incompat = p[2];
  if ((incompat & ~kIncompatSigned) != 0) {
    ++counters_.unsupported_flags;
    return Outcome::kDropByte;
  }
  const std::size_t length = p[1];
  const bool is_signed = (incompat & kIncompatSigned) != 0;
  const std::size_t total = kHeaderBytesV2 + length + kChecksumBytes + (is_signed ? kSignatureBytes : 0);
  if (available < total) return Outcome::kNeedMore;
  const std::uint32_t msgid = std::uint32_t{p[7]} | (std::uint32_t{p[8]} << 8) | (std::uint32_t{p[9]} << 16);
  const MessageInfo* info = lookup_(msgid);
  *consumed = total;
  if (info == nullptr) {
    // As the reference parsers do: the length is trusted and the frame
    // skipped whole (an autopilot streams many messages retrace never reads).
    ++counters_.unknown_messages;
    return Outcome::kSkipFrame;
  }
  const std::size_t checked = kHeaderBytesV2 - 1 + length;
  if (FrameChecksum(p + 1, checked, info->crc_extra) != ReadLe16(p + 1 + checked)) {
    ++counters_.bad_checksums;
    return Outcome::kDropByte;
  }
  if (is_signed) {
    ++counters_.signed_frames;
    return Outcome::kSkipFrame;
  }
  frame->header = {p[4], p[5], p[6]};
  frame->msgid = msgid;
  // Zero-filled to the known length; bytes beyond it (a newer definition
  // with more extensions) are ignored.
  frame->payload.assign(info->payload_bytes, 0);
  std::copy_n(p + kHeaderBytesV2, std::min<std::size_t>(length, info->payload_bytes), frame->payload.begin());
  return Outcome::kFrame;
}

Parser::Outcome Parser::TryV1(std::size_t at, std::size_t* consumed) {
  const std::uint8_t* p = pending_.data() + at;
  const std::size_t available = pending_.size() - at;
  if (available < kHeaderBytesV1) return Outcome::kNeedMore;
  const std::size_t length = p[1];
  const std::size_t total = kHeaderBytesV1 + length + kChecksumBytes;
  if (available < total) return Outcome::kNeedMore;
  // Only a v1 frame whose checksum proves it is one is skipped whole: a
  // stray 0xFE must not swallow the v2 frames after it.
  const MessageInfo* info = lookup_(p[5]);
  if (info == nullptr) return Outcome::kDropByte;
  const std::size_t checked = kHeaderBytesV1 - 1 + length;
  if (FrameChecksum(p + 1, checked, info->crc_extra) != ReadLe16(p + 1 + checked)) {
    ++counters_.bad_checksums;
    return Outcome::kDropByte;
  }
  ++counters_.v1_frames;
  *consumed = total;
  return Outcome::kSkipFrame;
}

}  // namespace retrace::mavlink

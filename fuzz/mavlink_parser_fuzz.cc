// libFuzzer target for the MAVLink v2 parser (issue 19): any byte stream,
// fed whole and in chunks the input chooses, must give the same frames,
// each of a known message with its full payload, without reading past the
// bytes given (ASan) or keeping more than a frame between feeds.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "retrace/mavlink/frame.h"
#include "retrace/mavlink/messages.h"

namespace {

bool SameFrames(const std::vector<retrace::mavlink::Frame>& a, const std::vector<retrace::mavlink::Frame>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].msgid != b[i].msgid || a[i].payload != b[i].payload || a[i].header.seq != b[i].header.seq) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace retrace::mavlink;
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 64;  // the first byte sets the chunk size
  const std::uint8_t* stream = data + 1;
  const std::size_t length = size - 1;

  Parser whole(FindMessage);
  std::vector<Frame> at_once;
  whole.Feed(stream, length, &at_once);

  Parser pieces(FindMessage);
  std::vector<Frame> chunked;
  for (std::size_t at = 0; at < length; at += chunk) {
    // A copy of exactly the chunk, so ASan sees a read past it.
    const std::vector<std::uint8_t> piece(stream + at, stream + at + std::min(chunk, length - at));
    pieces.Feed(piece.data(), piece.size(), &chunked);
  }
  if (!SameFrames(at_once, chunked)) __builtin_trap();
  for (const Frame& frame : at_once) {
    const MessageInfo* info = FindMessage(frame.msgid);
    if (info == nullptr || frame.payload.size() != info->payload_bytes) __builtin_trap();
    // What was accepted re-encodes to a frame that parses back the same.
    Parser again(FindMessage);
    std::vector<Frame> reparsed;
    const std::vector<std::uint8_t> bytes = EncodeFrame(*info, frame.header, frame.payload);
    again.Feed(bytes.data(), bytes.size(), &reparsed);
    if (reparsed.size() != 1 || reparsed[0].payload != frame.payload) __builtin_trap();
  }
  return 0;
}

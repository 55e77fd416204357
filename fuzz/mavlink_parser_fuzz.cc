// libFuzzer target for the MAVLink v2 parser (issue 19): any byte stream,
// fed whole and in chunks the input chooses, must give the same frames,
// each of a known message with its full payload, without reading past the
// bytes given (ASan) or keeping more than a frame between feeds. The same
// bytes then reach a VehicleLink as the autopilot's, with a command in
// flight: whatever they say (forged acks, absurd telemetry), the state it
// reports must stay sane.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "retrace/mavlink/frame.h"
#include "retrace/mavlink/messages.h"
#include "retrace/mavlink/vehicle_link.h"

namespace {

bool SameFrames(const std::vector<retrace::mavlink::Frame>& a, const std::vector<retrace::mavlink::Frame>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].msgid != b[i].msgid || a[i].payload != b[i].payload || a[i].header.seq != b[i].header.seq) return false;
  }
  return true;
}

// The fuzz input as what the autopilot sent, one chunk per Receive.
class InputTransport final : public retrace::mavlink::Transport {
 public:
  InputTransport(const std::uint8_t* bytes, std::size_t size, std::size_t chunk)
      : bytes_(bytes), size_(size), chunk_(chunk) {}
  retrace::Status Send(const std::uint8_t*, std::size_t) override { return retrace::Status::Ok(); }
  retrace::Status Receive(std::vector<std::uint8_t>* bytes, std::chrono::milliseconds) override {
    const std::size_t n = std::min(chunk_, size_ - at_);
    bytes->insert(bytes->end(), bytes_ + at_, bytes_ + at_ + n);
    at_ += n;
    return retrace::Status::Ok();
  }
  std::string Describe() const override { return "fuzz input"; }
  bool done() const { return at_ >= size_; }

 private:
  const std::uint8_t* bytes_;
  std::size_t size_, chunk_, at_ = 0;
};

void CheckLinkState(const std::uint8_t* stream, std::size_t length, std::size_t chunk) {
  using namespace retrace::mavlink;
  auto owned = std::make_unique<InputTransport>(stream, length, chunk);
  InputTransport* input = owned.get();
  VehicleLink link(std::move(owned));
  (void)link.RequestControlMode(0);  // refused before an autopilot is heard; kept in flight once one is
  double now = 0;
  for (int turn = 0; !input->done() && turn < 100000; ++turn, now += 0.3) {
    (void)link.Poll(now, std::chrono::milliseconds(0));
    if (turn == 0) (void)link.RequestArm(now);
    const VehicleState state = link.State(now);
    if (state.heading_deg && !(*state.heading_deg >= 0 && *state.heading_deg < 360)) __builtin_trap();
    if (state.height_m && !std::isfinite(*state.height_m)) __builtin_trap();
    if (state.forward_speed_mps && !std::isfinite(*state.forward_speed_mps)) __builtin_trap();
    for (std::uint16_t command : {kCmdDoSetMode, kCmdComponentArmDisarm}) {
      const CommandState c = link.Command(command);
      if (c.transmissions < 0 || c.transmissions > VehicleLinkOptions{}.commands.max_transmissions) __builtin_trap();
      if (c.Describe(command).empty()) __builtin_trap();
    }
  }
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
  CheckLinkState(stream, length, chunk);
  return 0;
}

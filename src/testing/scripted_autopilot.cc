#include "src/testing/scripted_autopilot.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <vector>

#include "retrace/mavlink/messages.h"

namespace retrace::testing {

int FreeLoopbackUdpPort() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address);
  socklen_t size = sizeof address;
  getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size);
  close(fd);
  return ntohs(address.sin_port);
}

ScriptedAutopilot::ScriptedAutopilot(const std::string& url) {
  if (!mavlink::OpenTransport(url, &transport_).ok()) {
    transport_.reset();
    return;
  }
  thread_ = std::thread([this] { Run(); });
}

ScriptedAutopilot::~ScriptedAutopilot() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ScriptedAutopilot::Run() {
  using namespace mavlink;
  Parser parser(FindMessage);
  std::uint8_t seq = 0;
  while (!stop_) {
    Heartbeat heartbeat;
    heartbeat.type = 2;        // MAV_TYPE_QUADROTOR
    heartbeat.autopilot = 12;  // MAV_AUTOPILOT_PX4
    heartbeat.base_mode = kModeFlagSafetyArmed | kModeFlagCustomModeEnabled;
    heartbeat.custom_mode = (offboard_ ? 6u : 3u) << 16;  // OFFBOARD, else POSCTL
    Attitude attitude;
    attitude.yaw = 1.0f;
    DistanceSensor range;
    range.min_distance = 10;
    range.max_distance = 1000;
    range.current_distance = 150;
    range.orientation = 25;
    // Drifting ahead at kDriftAheadMps over the ground, north-east along the yaw.
    LocalPositionNed local;
    local.z = -1.5f;
    local.vx = static_cast<float>(kDriftAheadMps * std::cos(attitude.yaw));
    local.vy = static_cast<float>(kDriftAheadMps * std::sin(attitude.yaw));
    std::vector<std::uint8_t> bytes = Encode(heartbeat, {seq++, 1, 1});
    for (const auto& more :
         {Encode(attitude, {seq++, 1, 1}), Encode(range, {seq++, 1, 1}), Encode(local, {seq++, 1, 1})}) {
      bytes.insert(bytes.end(), more.begin(), more.end());
    }
    (void)transport_->Send(bytes.data(), bytes.size());  // fails until the companion has spoken
    std::vector<std::uint8_t> received;
    (void)transport_->Receive(&received, std::chrono::milliseconds(50));
    std::vector<Frame> frames;
    parser.Feed(received.data(), received.size(), &frames);
    for (const Frame& frame : frames) {
      SetPositionTargetLocalNed target;
      Heartbeat companion;
      if (Decode(frame, &target)) {
        ++(offboard_ ? in_offboard_ : after_leaving_);
      } else if (Decode(frame, &companion)) {
        ++heartbeats_;
      }
    }
  }
}

}  // namespace retrace::testing

#pragma once

// A PX4 as far as retrace's vehicle link needs, for tests: heartbeats
// (armed, OFFBOARD until told otherwise), ATTITUDE, a downward
// DISTANCE_SENSOR and LOCAL_POSITION_NED (a slow drift ahead) at 20 Hz,
// over a real transport; it counts the velocity set-points it receives.
// The simulator as a full MAVLink vehicle (moving, rendering, failsafes)
// is issue 19's part 6; this one reports a drift but does not move.

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "retrace/mavlink/transport.h"

namespace retrace::testing {

// A UDP port on the loopback interface that was free a moment ago.
int FreeLoopbackUdpPort();

class ScriptedAutopilot {
 public:
  // The ground speed its LOCAL_POSITION_NED reports, straight ahead.
  static constexpr double kDriftAheadMps = 0.3;
  // Serves `url` (e.g. udpin://127.0.0.1:PORT) until destroyed.
  explicit ScriptedAutopilot(const std::string& url);
  ~ScriptedAutopilot();
  ScriptedAutopilot(const ScriptedAutopilot&) = delete;
  ScriptedAutopilot& operator=(const ScriptedAutopilot&) = delete;

  bool opened() const { return transport_ != nullptr; }
  void LeaveOffboard() { offboard_ = false; }
  int setpoints_in_offboard() const { return in_offboard_; }
  int setpoints_after_leaving() const { return after_leaving_; }
  int heartbeats_heard() const { return heartbeats_; }

 private:
  void Run();
  std::unique_ptr<mavlink::Transport> transport_;
  std::thread thread_;
  std::atomic<bool> stop_{false}, offboard_{true};
  std::atomic<int> in_offboard_{0}, after_leaving_{0}, heartbeats_{0};
};

}  // namespace retrace::testing

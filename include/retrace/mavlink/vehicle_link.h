#pragma once

// The companion side of a MAVLink link to a PX4 or ArduPilot flight
// controller: what the autopilot says (armed, mode, heading, height), when
// retrace may command it, and the velocity set-points. The facts it relies
// on are in ../shared/mavlink/README.md ("Mode facts", "Flying velocity
// setpoints"); docs/mavlink.md says what it does with them.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "retrace/core/status.h"
#include "retrace/core/velocity_command.h"
#include "retrace/mavlink/command_protocol.h"
#include "retrace/mavlink/frame.h"
#include "retrace/mavlink/transport.h"

namespace retrace::mavlink {

enum class AutopilotFlavor { kUnknown, kPx4, kArduPilot };
const char* AutopilotFlavorName(AutopilotFlavor flavor);

// Where the height comes from, best first: a downward range finder is
// height above the ground, as the seed paper's AR.Drone sonar; then the
// autopilot's height above home; then its local position.
enum class HeightSource { kNone, kDistanceSensor, kAltitudeRelative, kLocalPosition };
const char* HeightSourceName(HeightSource source);

struct VehicleLinkOptions {
  std::uint8_t sysid = 1;           // the companion shares the vehicle's system id
  std::uint8_t compid = 191;        // MAV_COMP_ID_ONBOARD_COMPUTER
  double heartbeat_period_s = 1.0;  // MAVLink's heartbeat protocol: at least 1 Hz
  // Nothing from the autopilot for this long: the link is lost (issue 19's
  // 1 s). Any frame counts, not only heartbeats: PX4 and ArduPilot send
  // HEARTBEAT at 1 Hz, so a 1 s heartbeat timeout would trip on every late
  // one, while ATTITUDE streams at 10-50 Hz.
  double link_timeout_s = 1.0;
  // And no heartbeat for this long: lost too (the mode and armed state are
  // stale). Two missed 1 Hz heartbeats; peers wait for 4-5 (mavlink.io).
  double heartbeat_timeout_s = 2.5;
  // A heading or height older than this is not used.
  double telemetry_max_age_s = 0.5;
  // While in control, set-points go out at least this often (PX4 leaves
  // OFFBOARD below 2 Hz; ArduCopter stops after GUID_TIMEOUT, 3 s).
  double min_setpoint_rate_hz = 10;
  // Each COMMAND_LONG waits for its COMMAND_ACK and is sent again without one.
  CommandProtocolOptions commands;
  Status Check() const;
};

// What the autopilot last said. Heading and height are present only when
// fresh (telemetry_max_age_s).
struct VehicleState {
  // The autopilot heard within link_timeout_s, and its heartbeat within
  // heartbeat_timeout_s.
  bool connected = false;
  AutopilotFlavor flavor = AutopilotFlavor::kUnknown;
  std::uint8_t target_sysid = 0, target_compid = 0;  // the autopilot, once heard
  bool armed = false;
  bool in_control_mode = false;  // PX4 OFFBOARD or ArduPilot GUIDED
  std::uint32_t custom_mode = 0;
  std::string mode;                   // "OFFBOARD", "GUIDED", "POSCTL", "AUTO.LOITER", "mode 5" ...
  std::optional<double> heading_deg;  // compass, from ATTITUDE.yaw
  std::optional<double> height_m;
  HeightSource height_source = HeightSource::kNone;
  // The velocity over the ground in the body's frame (+ ahead, + right):
  // LOCAL_POSITION_NED's vx, vy (the autopilot's estimate, from optical
  // flow where there is no GPS) turned by ATTITUDE's yaw. Present only
  // when both are fresh; the navigator's route odometer and its ground
  // velocity loop fly on it (Telemetry::forward_speed_mps).
  std::optional<double> forward_speed_mps;
  std::optional<double> lateral_speed_mps;
  double last_heartbeat_s = -1;
  double last_heard_s = -1;  // any frame from the autopilot
  // Home's altitude above mean sea level, from GLOBAL_POSITION_INT (alt -
  // relative_alt): what PX4's take-off altitude is measured from.
  std::optional<double> home_amsl_m;
  // EXTENDED_SYS_STATE's landed_state (kLanded*), once heard: PX4 and
  // ArduCopter say kLandedTakeoff while their take-off climbs.
  std::optional<std::uint8_t> landed_state;
};

// Folds the autopilot's messages into a VehicleState. Pure: no I/O, the
// clock passed in.
class VehicleTelemetry {
 public:
  explicit VehicleTelemetry(const VehicleLinkOptions& options = {});
  void OnFrame(const Frame& frame, double now_s);
  VehicleState State(double now_s) const;

 private:
  struct Reading {
    double value = 0;
    double stamp_s = -1e300;
  };
  bool FromAutopilot(const Frame& frame) const;
  VehicleLinkOptions options_;
  VehicleState heard_;
  Reading heading_;
  Reading heights_[4];                      // by HeightSource
  Reading velocity_north_, velocity_east_;  // LOCAL_POSITION_NED, one stamp
};

// May retrace command the vehicle now? The safety rules of issue 19:
// commands only while armed and in the control mode; the pilot leaving
// that mode stops them at once and for good (a new flight must be
// started); a lost link or camera gives hover (zero velocity) with the
// reason. Being lost is the navigator's to answer (NavigatorOptions::
// hover_when_lost_s), so that the simulator flies the same rule. Pure logic.
enum class GateAction { kCommand, kHover, kSilent };
struct GateDecision {
  GateAction action = GateAction::kSilent;
  std::string reason;  // why not kCommand, or that the command is the navigator's hover (Flight)
};

struct GateInputs {
  VehicleState vehicle;
  double camera_age_s = 0;  // since the last camera frame
};

struct ControlGateOptions {
  double camera_timeout_s = 0.5;
  Status Check() const;
};

class ControlGate {
 public:
  explicit ControlGate(const ControlGateOptions& options = {}) : options_(options) {}
  GateDecision Decide(const GateInputs& inputs);
  // The pilot took over (left the control mode after retrace had control).
  bool pilot_took_over() const { return took_over_; }

 private:
  ControlGateOptions options_;
  bool had_control_ = false;
  bool took_over_ = false;
};

// The link itself: reads the autopilot, sends heartbeats and set-points.
// Not thread-safe; call Poll often (every camera frame and between them).
class VehicleLink {
 public:
  VehicleLink(std::unique_ptr<Transport> transport, const VehicleLinkOptions& options = {});

  // Reads what arrives within `timeout`, and sends the heartbeat when due.
  Status Poll(double now_s, std::chrono::milliseconds timeout);
  VehicleState State(double now_s) const { return telemetry_.State(now_s); }
  // A body-frame velocity and yaw-rate set-point (SET_POSITION_TARGET_LOCAL_NED,
  // MAV_FRAME_BODY_NED, type_mask 0x05C7) to the autopilot heard.
  Status SendVelocity(const VelocityCommand& command, double now_s);
  // Only when the user asked for them (`--set-mode`, `--takeoff`): the
  // flavor's control mode (DO_SET_MODE), and arming.
  Status RequestControlMode(double now_s);
  Status RequestArm(double now_s);
  // MAV_CMD_NAV_TAKEOFF to `height_m` above home: ArduCopter takes param7
  // relative to home; PX4 takes it above mean sea level (home's from
  // GLOBAL_POSITION_INT), or NaN for its own MIS_TAKEOFF_ALT when home is
  // not known yet.
  Status RequestTakeoff(double height_m, double now_s);
  // Where the last request of `command` (kCmdDoSetMode, ...) stands: the
  // autopilot's COMMAND_ACK, or waiting, or unanswered after the
  // re-sends Poll made.
  CommandState Command(std::uint16_t command) const { return commands_.State(command); }
  // When the last set-point went out (-1: none), for the rate floor.
  double last_setpoint_s() const { return last_setpoint_s_; }
  const ParserCounters& counters() const { return parser_.counters(); }
  std::string Describe() const { return transport_->Describe(); }

 private:
  Status SendFrame(const std::vector<std::uint8_t>& frame);
  // The autopilot's answers among `frames`, then the re-sends due.
  Status RunCommandProtocol(const std::vector<Frame>& frames, double now_s);
  Status SendCommandLong(std::uint16_t command, float param1, float param2, float param3, double now_s,
                         float param7 = 0);
  FrameHeader NextHeader();

  std::unique_ptr<Transport> transport_;
  VehicleLinkOptions options_;
  Parser parser_;
  VehicleTelemetry telemetry_;
  CommandProtocol commands_;
  std::uint8_t seq_ = 0;
  double last_heartbeat_sent_s_ = -1e300;
  double last_setpoint_s_ = -1;
  double start_s_ = -1;
};

}  // namespace retrace::mavlink

#pragma once

// The autopilot side of a simulated PX4 quadrotor, as far as retrace's
// vehicle link needs it: what PX4 says (heartbeat with its custom modes,
// ATTITUDE, a downward DISTANCE_SENSOR), what it accepts (DO_SET_MODE,
// arming, body-frame velocity set-points) and its offboard rules (PX4 user
// guide, "Offboard Mode"; ../shared/mavlink/README.md, "Mode facts"):
//   - OFFBOARD is accepted only after set-points have streamed at more than
//     2 Hz for over a second;
//   - in OFFBOARD, set-points stopping for COM_OF_LOSS_T (1 s) is a
//     failsafe: PX4 switches to Hold (AUTO.LOITER) and hovers;
//   - in any other mode set-points are ignored and the vehicle holds.
//   - NAV_TAKEOFF (armed) climbs to its altitude above mean sea level (NaN:
//     MIS_TAKEOFF_ALT above home) in AUTO.TAKEOFF, then holds.
// Pure: frames in, frames out, the clock passed in; no sockets, no physics.

#include <cstdint>
#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/core/velocity_command.h"
#include "retrace/mavlink/frame.h"

namespace retrace::sim_vehicle {

// PX4's main modes (px4_custom_mode.h) and the AUTO sub-mode Hold uses.
enum class Px4Mode { kPosition, kOffboard, kHold, kTakeoff };
const char* Px4ModeName(Px4Mode mode);
std::uint32_t Px4CustomMode(Px4Mode mode);  // the HEARTBEAT's custom_mode

struct Px4ModelOptions {
  std::uint8_t sysid = 1, compid = 1;  // MAV_COMP_ID_AUTOPILOT1
  bool start_armed = true;             // in the air, hovering: a pilot took off
  // Home's altitude above mean sea level (the simulator's z of the ground
  // at the start), from which GLOBAL_POSITION_INT's relative_alt counts.
  double home_amsl_m = 0;
  double takeoff_climb_mps = 1.0;
  double default_takeoff_height_m = 2.5;  // MIS_TAKEOFF_ALT, when NAV_TAKEOFF's altitude is NaN
  // A take-off to more than this above home, or below it, is denied (a real
  // PX4 has its geofence and mission limits; without one a forged 1e30 m
  // would climb until the run ends). 120 m: the usual legal ceiling.
  double max_takeoff_height_m = 120;
  Px4Mode start_mode = Px4Mode::kPosition;
  double offboard_loss_timeout_s = 1.0;  // COM_OF_LOSS_T's default
  // What "streaming" means before OFFBOARD is accepted.
  double stream_min_rate_hz = 2.0;
  double stream_min_duration_s = 1.0;
  double heartbeat_period_s = 1.0;
  // Limits PX4's offboard velocity control enforces (MPC_XY_VEL_MAX etc.);
  // a set-point beyond them is clamped, a non-finite one dropped.
  double max_horizontal_mps = 5, max_vertical_mps = 2, max_yaw_rate_dps = 120;
  Status Check() const;
};

// What happened, for the vehicle's log and its verdict.
struct Px4Event {
  double time_s = 0;
  std::string text;  // "OFFBOARD accepted", "failsafe: offboard set-points lost ..."
};

// The sensors the autopilot reports this tick (the simulator's noisy ones).
struct Px4Readings {
  double heading_deg = 0;  // compass
  double yaw_rate_dps = 0;
  double range_m = 0;  // downward range finder
  double altitude_amsl_m = 0;  // the vehicle's altitude (the simulator's z)
};

class Px4Model {
 public:
  explicit Px4Model(const Px4ModelOptions& options = {});

  // One frame from the companion.
  void OnFrame(const mavlink::Frame& frame, double now_s);
  // Advances the failsafe clock and appends what the autopilot sends now:
  // ATTITUDE and DISTANCE_SENSOR every call, HEARTBEAT when due, and the
  // COMMAND_ACKs owed.
  void Tick(double now_s, const Px4Readings& readings, std::vector<std::uint8_t>* out);
  // What the inner loop flies now: the last set-point in OFFBOARD, else
  // hover (all zero).
  VelocityCommand Command() const;

  // The pilot's switch on the RC (a mode change the companion did not ask for).
  void PilotSetsMode(Px4Mode mode, double now_s);

  Px4Mode mode() const { return mode_; }
  bool armed() const { return armed_; }
  int setpoints() const { return setpoints_; }
  int setpoints_refused() const { return refused_; }  // wrong frame or mask, or not finite
  double offboard_s() const { return offboard_s_; }    // time spent in OFFBOARD
  const std::vector<Px4Event>& events() const { return events_; }
  // The last set-point heard and when (-1: none).
  const VelocityCommand& last_setpoint() const { return setpoint_; }
  double last_setpoint_s() const { return last_setpoint_s_; }

 private:
  void OnSetpoint(const mavlink::Frame& frame, double now_s);
  void OnCommand(const mavlink::Frame& frame, double now_s);
  std::uint8_t OnTakeoff(float altitude_amsl_m, double now_s);
  void Report(double now_s, const Px4Readings& readings, std::vector<std::uint8_t>* out);
  bool Streaming(double now_s) const;
  void SetMode(Px4Mode mode, double now_s, const std::string& why);
  mavlink::FrameHeader Header();

  Px4ModelOptions options_;
  Px4Mode mode_;
  bool armed_;
  std::uint8_t seq_ = 0;
  double start_s_ = -1;
  double last_heartbeat_s_ = -1e300;
  double last_tick_s_ = -1;
  VelocityCommand setpoint_;
  double last_setpoint_s_ = -1;
  double stream_since_s_ = -1;  // start of the current unbroken stream
  double altitude_amsl_m_ = 0;  // as last ticked
  double takeoff_target_amsl_m_ = 0;
  int setpoints_ = 0, refused_ = 0;
  double offboard_s_ = 0;
  struct Ack {
    std::uint16_t command;
    std::uint8_t result;
  };
  std::vector<Ack> acks_;
  std::vector<Px4Event> events_;
};

}  // namespace retrace::sim_vehicle

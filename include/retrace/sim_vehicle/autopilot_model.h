#pragma once

// The autopilot side of a simulated quadrotor, PX4 or ArduCopter, as far
// as retrace's vehicle link needs it: what it says (heartbeat with its
// custom modes, ATTITUDE, a downward DISTANCE_SENSOR, GLOBAL_POSITION_INT
// altitudes), what it accepts (DO_SET_MODE, arming, NAV_TAKEOFF, body-frame
// velocity set-points) and its rules (../shared/mavlink/README.md, "Mode
// facts" and "Flying velocity setpoints").
// PX4 (user guide, "Offboard Mode"):
//   - OFFBOARD is accepted only after set-points have streamed at more than
//     2 Hz for over a second;
//   - in OFFBOARD, set-points stopping for COM_OF_LOSS_T (1 s) is a
//     failsafe: PX4 switches to Hold (AUTO.LOITER) and hovers;
//   - in any other mode set-points are ignored and the vehicle holds;
//   - NAV_TAKEOFF (armed) climbs to its altitude above mean sea level (NaN:
//     MIS_TAKEOFF_ALT above home) in AUTO.TAKEOFF, then holds.
// ArduCopter (dev docs, "Copter Commands in Guided Mode"):
//   - GUIDED is accepted at any time; set-points are used only in GUIDED,
//     and not on the ground;
//   - set-points stopping for GUID_TIMEOUT (3 s) stop the vehicle, which
//     stays in GUIDED;
//   - NAV_TAKEOFF (GUIDED, armed, on the ground) climbs to param7 metres
//     above home; a velocity set-point during the climb replaces the
//     take-off (ModeGuided switches to velocity control), as on a real
//     ArduCopter, so a companion must stay silent until it is up.
// Pure: frames in, frames out, the clock passed in; no sockets, no physics.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/core/velocity_command.h"
#include "retrace/mavlink/frame.h"

namespace retrace::sim_vehicle {

enum class Firmware { kPx4, kArduCopter };
const char* FirmwareName(Firmware firmware);  // "px4", "ardupilot"
bool ParseFirmware(const std::string& name, Firmware* firmware);

// What flies the vehicle, whichever firmware it runs.
enum class AutopilotMode {
  kPilot,      // PX4 POSCTL, ArduCopter LOITER: the pilot's sticks (centred: holding)
  kCompanion,  // PX4 OFFBOARD, ArduCopter GUIDED: set-points
  kHold,       // PX4 Hold (AUTO.LOITER), its offboard failsafe
  kTakeoff,    // PX4 AUTO.TAKEOFF; ArduCopter GUIDED climbing after NAV_TAKEOFF
};
// "POSCTL", "OFFBOARD", "AUTO.LOITER", "AUTO.TAKEOFF"; "LOITER", "GUIDED",
// "GUIDED" (no Hold on ArduCopter), "GUIDED"; as retrace reads them back.
const char* AutopilotModeName(Firmware firmware, AutopilotMode mode);
// The HEARTBEAT's custom_mode: px4_custom_mode.h's main and sub-mode, or
// ArduCopter's Mode::Number.
std::uint32_t CustomMode(Firmware firmware, AutopilotMode mode);

struct AutopilotModelOptions {
  Firmware firmware = Firmware::kPx4;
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
  AutopilotMode start_mode = AutopilotMode::kPilot;
  double offboard_loss_timeout_s = 1.0;  // COM_OF_LOSS_T's default
  double guided_timeout_s = 3.0;         // ArduCopter's GUID_TIMEOUT default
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
struct AutopilotEvent {
  double time_s = 0;
  std::string text;  // "OFFBOARD accepted", "failsafe: offboard set-points lost ..."
};

// The sensors the autopilot reports this tick (the simulator's noisy ones).
struct AutopilotReadings {
  double heading_deg = 0;  // compass
  double yaw_rate_dps = 0;
  double range_m = 0;          // downward range finder
  double altitude_amsl_m = 0;  // the vehicle's altitude (the simulator's z)
  // Its velocity estimate over the ground (optical flow turned by the
  // compass), for LOCAL_POSITION_NED; NaN: it has none, and sends none.
  double ground_north_mps = std::numeric_limits<double>::quiet_NaN();
  double ground_east_mps = std::numeric_limits<double>::quiet_NaN();
};

class AutopilotModel {
 public:
  explicit AutopilotModel(const AutopilotModelOptions& options = {});

  // One frame from the companion.
  void OnFrame(const mavlink::Frame& frame, double now_s);
  // Advances the failsafe clock and appends what the autopilot sends now:
  // ATTITUDE, DISTANCE_SENSOR, EXTENDED_SYS_STATE (landed, taking off, in
  // the air), GLOBAL_POSITION_INT and, with a velocity estimate,
  // LOCAL_POSITION_NED every call, HEARTBEAT when due, and the
  // COMMAND_ACKs owed.
  void Tick(double now_s, const AutopilotReadings& readings, std::vector<std::uint8_t>* out);
  // What the inner loop flies now: the last set-point in OFFBOARD, else
  // hover (all zero).
  VelocityCommand Command() const;

  // The pilot's switch on the RC (a mode change the companion did not ask for).
  void PilotSetsMode(AutopilotMode mode, double now_s);

  AutopilotMode mode() const { return mode_; }
  const char* mode_name() const { return AutopilotModeName(options_.firmware, mode_); }
  // Set-points fly the vehicle: in OFFBOARD, or in GUIDED with a stream
  // younger than GUID_TIMEOUT (as of the last Tick()).
  bool companion_flying() const;
  bool armed() const { return armed_; }
  int setpoints() const { return setpoints_; }
  int setpoints_refused() const { return refused_; }              // wrong frame or mask, or not finite
  int takeoffs_abandoned() const { return takeoffs_abandoned_; }  // ArduCopter: a set-point during the climb
  double offboard_s() const { return offboard_s_; }               // time in OFFBOARD (GUIDED)
  const std::vector<AutopilotEvent>& events() const { return events_; }
  // The last set-point heard and when (-1: none).
  const VelocityCommand& last_setpoint() const { return setpoint_; }
  double last_setpoint_s() const { return last_setpoint_s_; }

 private:
  void OnSetpoint(const mavlink::Frame& frame, double now_s);
  void OnCommand(const mavlink::Frame& frame, double now_s);
  std::uint8_t OnTakeoff(float param7, double now_s);
  std::uint8_t OnSetMode(float custom_mode, double now_s);
  bool Landed() const { return altitude_amsl_m_ - options_.home_amsl_m < 0.3; }
  void Report(double now_s, const AutopilotReadings& readings, std::vector<std::uint8_t>* out);
  bool Streaming(double now_s) const;
  void SetMode(AutopilotMode mode, double now_s, const std::string& why);
  mavlink::FrameHeader Header();

  AutopilotModelOptions options_;
  AutopilotMode mode_;
  bool armed_;
  std::uint8_t seq_ = 0;
  double start_s_ = -1;
  double last_heartbeat_s_ = -1e300;
  double last_tick_s_ = -1;
  VelocityCommand setpoint_;
  double last_setpoint_s_ = -1;
  double stream_since_s_ = -1;                   // start of the current unbroken stream
  double altitude_amsl_m_ = 0;                   // as last ticked
  double local_north_m_ = 0, local_east_m_ = 0;  // the velocity estimate, integrated since the start
  double takeoff_target_amsl_m_ = 0;
  int setpoints_ = 0, refused_ = 0, takeoffs_abandoned_ = 0;
  bool guided_timed_out_ = true;  // ArduCopter: no set-point within GUID_TIMEOUT (none yet, at first)
  double offboard_s_ = 0;
  struct Ack {
    std::uint16_t command;
    std::uint8_t result;
  };
  std::vector<Ack> acks_;
  std::vector<AutopilotEvent> events_;
};

}  // namespace retrace::sim_vehicle

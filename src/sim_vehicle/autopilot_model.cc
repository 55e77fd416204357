#include "retrace/sim_vehicle/autopilot_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "retrace/mavlink/autopilot_modes.h"
#include "retrace/mavlink/messages.h"

namespace retrace::sim_vehicle {
namespace {

using namespace mavlink;

float Radians(double degrees) { return static_cast<float>(degrees * M_PI / 180.0); }

double Clamp(double v, double limit) { return std::clamp(v, -limit, limit); }

}  // namespace

const char* FirmwareName(Firmware firmware) { return firmware == Firmware::kPx4 ? "px4" : "ardupilot"; }

bool ParseFirmware(const std::string& name, Firmware* firmware) {
  if (name == "px4")
    *firmware = Firmware::kPx4;
  else if (name == "ardupilot")
    *firmware = Firmware::kArduCopter;
  else
    return false;
  return true;
}

const char* AutopilotModeName(Firmware firmware, AutopilotMode mode) {
  if (firmware == Firmware::kArduCopter) return mode == AutopilotMode::kPilot ? "LOITER" : "GUIDED";
  switch (mode) {
    case AutopilotMode::kPilot: return "POSCTL";
    case AutopilotMode::kCompanion: return "OFFBOARD";
    case AutopilotMode::kHold: return "AUTO.LOITER";
    case AutopilotMode::kTakeoff: return "AUTO.TAKEOFF";
  }
  return "?";
}

std::uint32_t CustomMode(Firmware firmware, AutopilotMode mode) {
  if (firmware == Firmware::kArduCopter) return mode == AutopilotMode::kPilot ? kCopterLoiter : kCopterGuided;
  switch (mode) {
    case AutopilotMode::kPilot: return kPx4MainPosition << 16;
    case AutopilotMode::kCompanion: return kPx4MainOffboard << 16;
    case AutopilotMode::kHold: return (kPx4MainAuto << 16) | (kPx4AutoSubLoiter << 24);
    case AutopilotMode::kTakeoff: return (kPx4MainAuto << 16) | (kPx4AutoSubTakeoff << 24);
  }
  return 0;
}

Status AutopilotModelOptions::Check() const {
  const std::string who = std::string("simulated ") + (firmware == Firmware::kPx4 ? "PX4" : "ArduCopter");
  for (double v : {offboard_loss_timeout_s, stream_min_rate_hz, stream_min_duration_s, heartbeat_period_s,
                   max_horizontal_mps, max_vertical_mps, max_yaw_rate_dps, takeoff_climb_mps, default_takeoff_height_m,
                   max_takeoff_height_m, guided_timeout_s}) {
    if (!(v > 0 && v < 1e4)) return Status::InvalidArgument(who + ": timeouts, rates and limits must be > 0");
  }
  if (!std::isfinite(home_amsl_m)) return Status::InvalidArgument(who + ": home_amsl_m must be finite");
  if (firmware == Firmware::kArduCopter && start_mode == AutopilotMode::kHold) {
    return Status::InvalidArgument("simulated ArduCopter: it has no Hold mode to start in");
  }
  return Status::Ok();
}

AutopilotModel::AutopilotModel(const AutopilotModelOptions& options)
    : options_(options), mode_(options.start_mode), armed_(options.start_armed) {}

FrameHeader AutopilotModel::Header() { return {seq_++, options_.sysid, options_.compid}; }

bool AutopilotModel::Streaming(double now_s) const {
  return stream_since_s_ >= 0 && now_s - last_setpoint_s_ <= 1.0 / options_.stream_min_rate_hz &&
         now_s - stream_since_s_ >= options_.stream_min_duration_s;
}

void AutopilotModel::SetMode(AutopilotMode mode, double now_s, const std::string& why) {
  if (mode == mode_) return;
  const std::string from = AutopilotModeName(options_.firmware, mode_), to = AutopilotModeName(options_.firmware, mode);
  // ArduCopter's take-off is GUIDED's own: one name, no change to show.
  events_.push_back({now_s, (from == to ? to : from + " -> " + to) + ": " + why});
  mode_ = mode;
}

void AutopilotModel::PilotSetsMode(AutopilotMode mode, double now_s) { SetMode(mode, now_s, "the pilot's switch"); }

void AutopilotModel::OnFrame(const Frame& frame, double now_s) {
  if (start_s_ < 0) start_s_ = now_s;
  if (frame.msgid == SetPositionTargetLocalNed::kInfo.id) OnSetpoint(frame, now_s);
  if (frame.msgid == CommandLong::kInfo.id) OnCommand(frame, now_s);
}

void AutopilotModel::OnSetpoint(const Frame& frame, double now_s) {
  SetPositionTargetLocalNed target;
  if (!Decode(frame, &target) || target.target_system != options_.sysid) return;
  // PX4's mavlink_receiver takes LOCAL_NED and BODY_NED, ArduCopter also
  // BODY_OFFSET_NED (rotated by heading only, as BODY_NED); this vehicle
  // models only the body forms of velocity and yaw rate retrace sends.
  const bool finite = std::isfinite(target.vx) && std::isfinite(target.vy) && std::isfinite(target.vz) &&
                      std::isfinite(target.yaw_rate);
  const bool body = target.coordinate_frame == kFrameBodyNed ||
                    (options_.firmware == Firmware::kArduCopter && target.coordinate_frame == kFrameBodyOffsetNed);
  if (!body || target.type_mask != kTypeMaskVelocityYawRate || !finite) {
    if (refused_++ == 0) {
      char text[120];
      std::snprintf(text, sizeof text, "set-point refused (frame %d, type_mask 0x%04X%s)", target.coordinate_frame,
                    target.type_mask, finite ? "" : ", not finite");
      events_.push_back({now_s, text});
    }
    return;
  }
  ++setpoints_;
  if (last_setpoint_s_ < 0 || now_s - last_setpoint_s_ > 1.0 / options_.stream_min_rate_hz) stream_since_s_ = now_s;
  last_setpoint_s_ = now_s;
  // FRD body frame to retrace's axes (docs/mavlink.md): z is down.
  setpoint_.forward_mps = Clamp(target.vx, options_.max_horizontal_mps);
  setpoint_.lateral_mps = Clamp(target.vy, options_.max_horizontal_mps);
  setpoint_.vertical_mps = Clamp(-target.vz, options_.max_vertical_mps);
  setpoint_.yaw_rate_dps = Clamp(target.yaw_rate * 180.0 / M_PI, options_.max_yaw_rate_dps);
  guided_timed_out_ = false;
  if (options_.firmware == Firmware::kArduCopter && mode_ == AutopilotMode::kTakeoff) {
    ++takeoffs_abandoned_;
    SetMode(AutopilotMode::kCompanion, now_s, "take-off abandoned: a velocity set-point replaced it");
  }
}

void AutopilotModel::OnCommand(const Frame& frame, double now_s) {
  CommandLong command;
  if (!Decode(frame, &command) || command.target_system != options_.sysid) return;
  std::uint8_t result = kMavResultUnsupported;
  if (command.command == kCmdNavTakeoff) {
    result = OnTakeoff(command.param7, now_s);
  } else if (command.command == kCmdComponentArmDisarm) {
    armed_ = command.param1 > 0.5f;
    events_.push_back({now_s, armed_ ? "armed by the companion" : "disarmed by the companion"});
    result = kMavResultAccepted;
  } else if (command.command == kCmdDoSetMode) {
    result = OnSetMode(command.param2, now_s);
  }
  acks_.push_back({command.command, result});
}

std::uint8_t AutopilotModel::OnSetMode(float custom_mode, double now_s) {
  const auto mode = static_cast<std::uint32_t>(std::lround(custom_mode));
  if (options_.firmware == Firmware::kArduCopter) {
    if (mode != kCopterGuided && mode != kCopterLoiter) return kMavResultDenied;
    SetMode(mode == kCopterGuided ? AutopilotMode::kCompanion : AutopilotMode::kPilot, now_s, "asked by the companion");
    return kMavResultAccepted;
  }
  if (mode == kPx4MainOffboard) {
    // PX4 refuses OFFBOARD until set-points stream (its offboard guide).
    if (!(Streaming(now_s) && armed_)) {
      events_.push_back({now_s, "OFFBOARD refused: no set-point stream yet"});
      return kMavResultTemporarilyRejected;
    }
    SetMode(AutopilotMode::kCompanion, now_s, "asked by the companion");
    return kMavResultAccepted;
  }
  if (mode == kPx4MainPosition) {
    SetMode(AutopilotMode::kPilot, now_s, "asked by the companion");
    return kMavResultAccepted;
  }
  return kMavResultDenied;
}

// param7: PX4 reads an altitude above mean sea level (NaN: MIS_TAKEOFF_ALT
// above home), ArduCopter metres above home (common.xml leaves the frame
// to the autopilot).
std::uint8_t AutopilotModel::OnTakeoff(float param7, double now_s) {
  if (!armed_) {
    events_.push_back({now_s, "take-off refused: not armed"});
    return kMavResultDenied;
  }
  const bool copter = options_.firmware == Firmware::kArduCopter;
  if (copter && (mode_ != AutopilotMode::kCompanion || !Landed())) {
    events_.push_back({now_s, "take-off refused: ArduCopter takes off from the ground in GUIDED"});
    return kMavResultDenied;
  }
  double target = options_.home_amsl_m + options_.default_takeoff_height_m;
  if (copter) {
    target = options_.home_amsl_m + param7;  // NaN stays NaN: refused below
  } else if (std::isfinite(param7)) {
    target = param7;
  }
  const double height = target - options_.home_amsl_m;
  if (!(height > 0 && height <= options_.max_takeoff_height_m)) {
    events_.push_back({now_s, "take-off refused: " + std::to_string(height) + " m above home is outside (0, " +
                                  std::to_string(options_.max_takeoff_height_m) + "]"});
    return kMavResultDenied;
  }
  takeoff_target_amsl_m_ = target;
  SetMode(AutopilotMode::kTakeoff, now_s, "take-off asked by the companion");
  return kMavResultAccepted;
}

bool AutopilotModel::companion_flying() const {
  return mode_ == AutopilotMode::kCompanion && !(options_.firmware == Firmware::kArduCopter && guided_timed_out_);
}

void AutopilotModel::Tick(double now_s, const AutopilotReadings& readings, std::vector<std::uint8_t>* out) {
  if (start_s_ < 0) start_s_ = now_s;
  altitude_amsl_m_ = readings.altitude_amsl_m;
  if (mode_ == AutopilotMode::kTakeoff && altitude_amsl_m_ >= takeoff_target_amsl_m_ - 0.05) {
    // PX4 holds in AUTO.LOITER; ArduCopter's GUIDED holds where it is.
    const bool copter = options_.firmware == Firmware::kArduCopter;
    SetMode(copter ? AutopilotMode::kCompanion : AutopilotMode::kHold, now_s, "take-off altitude reached");
    if (copter) guided_timed_out_ = true;  // nothing to fly until set-points come
  }
  if (mode_ == AutopilotMode::kCompanion && last_tick_s_ >= 0) offboard_s_ += now_s - last_tick_s_;
  if (last_tick_s_ >= 0 && std::isfinite(readings.ground_north_mps) && std::isfinite(readings.ground_east_mps)) {
    local_north_m_ += readings.ground_north_mps * (now_s - last_tick_s_);
    local_east_m_ += readings.ground_east_mps * (now_s - last_tick_s_);
  }
  last_tick_s_ = now_s;
  const bool stale = last_setpoint_s_ < 0 ||
                     now_s - last_setpoint_s_ > (options_.firmware == Firmware::kPx4 ? options_.offboard_loss_timeout_s
                                                                                     : options_.guided_timeout_s);
  if (mode_ == AutopilotMode::kCompanion && stale) {
    if (options_.firmware == Firmware::kPx4) {
      SetMode(AutopilotMode::kHold, now_s, "failsafe: offboard set-points stopped, holding position");
    } else if (!guided_timed_out_) {
      guided_timed_out_ = true;
      if (last_setpoint_s_ >= 0) events_.push_back({now_s, "GUIDED: set-points stopped for GUID_TIMEOUT, stopping"});
    }
  }
  Report(now_s, readings, out);
}

void AutopilotModel::Report(double now_s, const AutopilotReadings& readings, std::vector<std::uint8_t>* out) {
  const auto append = [out](const std::vector<std::uint8_t>& frame) {
    out->insert(out->end(), frame.begin(), frame.end());
  };
  const auto boot_ms = static_cast<std::uint32_t>((now_s - start_s_) * 1000);
  if (now_s - last_heartbeat_s_ >= options_.heartbeat_period_s) {
    last_heartbeat_s_ = now_s;
    Heartbeat heartbeat;
    heartbeat.type = kMavTypeQuadrotor;
    heartbeat.autopilot = options_.firmware == Firmware::kPx4 ? kMavAutopilotPx4 : kMavAutopilotArduPilotMega;
    heartbeat.base_mode = static_cast<std::uint8_t>(kModeFlagCustomModeEnabled | (armed_ ? kModeFlagSafetyArmed : 0));
    heartbeat.custom_mode = CustomMode(options_.firmware, mode_);
    heartbeat.system_status = armed_ ? kMavStateActive : kMavStateStandby;
    append(Encode(heartbeat, Header()));
  }
  for (const Ack& ack : acks_) {
    CommandAck message;
    message.command = ack.command;
    message.result = ack.result;
    append(Encode(message, Header()));
  }
  acks_.clear();
  Attitude attitude;
  attitude.time_boot_ms = boot_ms;
  // ATTITUDE.yaw is in [-pi, pi], clockwise from north.
  attitude.yaw = Radians(readings.heading_deg > 180 ? readings.heading_deg - 360 : readings.heading_deg);
  attitude.yawspeed = Radians(readings.yaw_rate_dps);
  append(Encode(attitude, Header()));
  DistanceSensor range;
  range.time_boot_ms = boot_ms;
  range.min_distance = 10;
  range.max_distance = 4000;
  range.current_distance = static_cast<std::uint16_t>(std::clamp(std::lround(readings.range_m * 100), 10L, 4000L));
  range.orientation = kMavSensorRotationPitch270;
  append(Encode(range, Header()));
  ExtendedSysState extended;
  extended.landed_state = mode_ == AutopilotMode::kTakeoff ? kLandedTakeoff : Landed() ? kLandedOnGround : kLandedInAir;
  append(Encode(extended, Header()));
  GlobalPositionInt global;  // only the altitudes: this vehicle has no GPS fix to give
  global.time_boot_ms = boot_ms;
  global.alt = static_cast<std::int32_t>(std::lround(readings.altitude_amsl_m * 1000));
  global.relative_alt =
      static_cast<std::int32_t>(std::lround((readings.altitude_amsl_m - options_.home_amsl_m) * 1000));
  global.hdg = UINT16_MAX;
  append(Encode(global, Header()));
  if (std::isfinite(readings.ground_north_mps) && std::isfinite(readings.ground_east_mps)) {
    LocalPositionNed local;  // from the flow alone: the position drifts, the velocity does not
    local.time_boot_ms = boot_ms;
    local.x = static_cast<float>(local_north_m_);
    local.y = static_cast<float>(local_east_m_);
    local.z = static_cast<float>(options_.home_amsl_m - readings.altitude_amsl_m);
    local.vx = static_cast<float>(readings.ground_north_mps);
    local.vy = static_cast<float>(readings.ground_east_mps);
    append(Encode(local, Header()));
  }
}

VelocityCommand AutopilotModel::Command() const {
  if (mode_ == AutopilotMode::kCompanion) {
    if (options_.firmware == Firmware::kPx4) return setpoint_;
    // ArduCopter: on the ground no set-point lifts it (its ground
    // handling); after GUID_TIMEOUT it stops.
    return companion_flying() && !Landed() ? setpoint_ : VelocityCommand{};
  }
  VelocityCommand climb;
  if (mode_ == AutopilotMode::kTakeoff) {
    climb.vertical_mps = std::clamp(takeoff_target_amsl_m_ - altitude_amsl_m_, 0.0, options_.takeoff_climb_mps);
  }
  return climb;
}

}  // namespace retrace::sim_vehicle

#include "retrace/sim_vehicle/px4_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "retrace/mavlink/messages.h"

namespace retrace::sim_vehicle {
namespace {

using namespace mavlink;

// px4_custom_mode.h: main mode in bits 16-23, sub-mode in bits 24-31.
constexpr std::uint32_t kMainPosition = 3, kMainAuto = 4, kMainOffboard = 6, kAutoSubTakeoff = 2, kAutoSubLoiter = 3;
constexpr std::uint8_t kMavTypeQuadrotor = 2, kMavAutopilotPx4 = 12, kMavStateStandby = 3;
constexpr std::uint8_t kResultAccepted = 0, kResultTemporarilyRejected = 1, kResultDenied = 2,
                       kResultUnsupported = 3;
constexpr std::uint8_t kOrientationDown = 25;  // MAV_SENSOR_ROTATION_PITCH_270

float Radians(double degrees) { return static_cast<float>(degrees * M_PI / 180.0); }

double Clamp(double v, double limit) { return std::clamp(v, -limit, limit); }

}  // namespace

const char* Px4ModeName(Px4Mode mode) {
  switch (mode) {
    case Px4Mode::kPosition: return "POSCTL";
    case Px4Mode::kOffboard: return "OFFBOARD";
    case Px4Mode::kHold: return "AUTO.LOITER";
    case Px4Mode::kTakeoff: return "AUTO.TAKEOFF";
  }
  return "?";
}

std::uint32_t Px4CustomMode(Px4Mode mode) {
  switch (mode) {
    case Px4Mode::kPosition: return kMainPosition << 16;
    case Px4Mode::kOffboard: return kMainOffboard << 16;
    case Px4Mode::kHold: return (kMainAuto << 16) | (kAutoSubLoiter << 24);
    case Px4Mode::kTakeoff: return (kMainAuto << 16) | (kAutoSubTakeoff << 24);
  }
  return 0;
}

Status Px4ModelOptions::Check() const {
  for (double v : {offboard_loss_timeout_s, stream_min_rate_hz, stream_min_duration_s, heartbeat_period_s,
                   max_horizontal_mps, max_vertical_mps, max_yaw_rate_dps, takeoff_climb_mps,
                   default_takeoff_height_m, max_takeoff_height_m}) {
    if (!(v > 0 && v < 1e4)) return Status::InvalidArgument("simulated PX4: timeouts, rates and limits must be > 0");
  }
  if (!std::isfinite(home_amsl_m)) return Status::InvalidArgument("simulated PX4: home_amsl_m must be finite");
  return Status::Ok();
}

Px4Model::Px4Model(const Px4ModelOptions& options)
    : options_(options), mode_(options.start_mode), armed_(options.start_armed) {}

FrameHeader Px4Model::Header() { return {seq_++, options_.sysid, options_.compid}; }

bool Px4Model::Streaming(double now_s) const {
  return stream_since_s_ >= 0 && now_s - last_setpoint_s_ <= 1.0 / options_.stream_min_rate_hz &&
         now_s - stream_since_s_ >= options_.stream_min_duration_s;
}

void Px4Model::SetMode(Px4Mode mode, double now_s, const std::string& why) {
  if (mode == mode_) return;
  events_.push_back({now_s, std::string(Px4ModeName(mode_)) + " -> " + Px4ModeName(mode) + ": " + why});
  mode_ = mode;
}

void Px4Model::PilotSetsMode(Px4Mode mode, double now_s) { SetMode(mode, now_s, "the pilot's switch"); }

void Px4Model::OnFrame(const Frame& frame, double now_s) {
  if (start_s_ < 0) start_s_ = now_s;
  if (frame.msgid == SetPositionTargetLocalNed::kInfo.id) OnSetpoint(frame, now_s);
  if (frame.msgid == CommandLong::kInfo.id) OnCommand(frame, now_s);
}

void Px4Model::OnSetpoint(const Frame& frame, double now_s) {
  SetPositionTargetLocalNed target;
  if (!Decode(frame, &target) || target.target_system != options_.sysid) return;
  // PX4's mavlink_receiver takes LOCAL_NED and BODY_NED; this vehicle only
  // needs the velocity-and-yaw-rate body form retrace sends.
  const bool finite = std::isfinite(target.vx) && std::isfinite(target.vy) && std::isfinite(target.vz) &&
                      std::isfinite(target.yaw_rate);
  if (target.coordinate_frame != kFrameBodyNed || target.type_mask != kTypeMaskVelocityYawRate || !finite) {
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
}

void Px4Model::OnCommand(const Frame& frame, double now_s) {
  CommandLong command;
  if (!Decode(frame, &command) || command.target_system != options_.sysid) return;
  std::uint8_t result = kResultUnsupported;
  if (command.command == kCmdNavTakeoff) {
    result = OnTakeoff(command.param7, now_s);
  } else if (command.command == kCmdComponentArmDisarm) {
    armed_ = command.param1 > 0.5f;
    events_.push_back({now_s, armed_ ? "armed by the companion" : "disarmed by the companion"});
    result = kResultAccepted;
  } else if (command.command == kCmdDoSetMode) {
    const auto main = static_cast<std::uint32_t>(std::lround(command.param2));
    if (main == kMainOffboard) {
      // PX4 refuses OFFBOARD until set-points stream (its offboard guide).
      result = Streaming(now_s) && armed_ ? kResultAccepted : kResultTemporarilyRejected;
      if (result == kResultAccepted) {
        SetMode(Px4Mode::kOffboard, now_s, "asked by the companion");
      } else {
        events_.push_back({now_s, "OFFBOARD refused: no set-point stream yet"});
      }
    } else if (main == kMainPosition) {
      SetMode(Px4Mode::kPosition, now_s, "asked by the companion");
      result = kResultAccepted;
    } else {
      result = kResultDenied;
    }
  }
  acks_.push_back({command.command, result});
}

std::uint8_t Px4Model::OnTakeoff(float altitude_amsl_m, double now_s) {
  if (!armed_) {
    events_.push_back({now_s, "take-off refused: not armed"});
    return kResultDenied;
  }
  const double target = std::isfinite(altitude_amsl_m) ? altitude_amsl_m
                                                       : options_.home_amsl_m + options_.default_takeoff_height_m;
  const double height = target - options_.home_amsl_m;
  if (!(height > 0 && height <= options_.max_takeoff_height_m)) {
    events_.push_back({now_s, "take-off refused: " + std::to_string(height) + " m above home is outside (0, " +
                                  std::to_string(options_.max_takeoff_height_m) + "]"});
    return kResultDenied;
  }
  takeoff_target_amsl_m_ = target;
  SetMode(Px4Mode::kTakeoff, now_s, "take-off asked by the companion");
  return kResultAccepted;
}

void Px4Model::Tick(double now_s, const Px4Readings& readings, std::vector<std::uint8_t>* out) {
  if (start_s_ < 0) start_s_ = now_s;
  altitude_amsl_m_ = readings.altitude_amsl_m;
  if (mode_ == Px4Mode::kTakeoff && altitude_amsl_m_ >= takeoff_target_amsl_m_ - 0.05) {
    SetMode(Px4Mode::kHold, now_s, "take-off altitude reached");
  }
  if (mode_ == Px4Mode::kOffboard && last_tick_s_ >= 0) offboard_s_ += now_s - last_tick_s_;
  last_tick_s_ = now_s;
  if (mode_ == Px4Mode::kOffboard && (last_setpoint_s_ < 0 || now_s - last_setpoint_s_ > options_.offboard_loss_timeout_s)) {
    SetMode(Px4Mode::kHold, now_s, "failsafe: offboard set-points stopped, holding position");
  }
  Report(now_s, readings, out);
}

void Px4Model::Report(double now_s, const Px4Readings& readings, std::vector<std::uint8_t>* out) {
  const auto append = [out](const std::vector<std::uint8_t>& frame) { out->insert(out->end(), frame.begin(), frame.end()); };
  const auto boot_ms = static_cast<std::uint32_t>((now_s - start_s_) * 1000);
  if (now_s - last_heartbeat_s_ >= options_.heartbeat_period_s) {
    last_heartbeat_s_ = now_s;
    Heartbeat heartbeat;
    heartbeat.type = kMavTypeQuadrotor;
    heartbeat.autopilot = kMavAutopilotPx4;
    heartbeat.base_mode = static_cast<std::uint8_t>(kModeFlagCustomModeEnabled | (armed_ ? kModeFlagSafetyArmed : 0));
    heartbeat.custom_mode = Px4CustomMode(mode_);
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
  range.orientation = kOrientationDown;
  append(Encode(range, Header()));
  GlobalPositionInt global;  // only the altitudes: this vehicle has no GPS fix to give
  global.time_boot_ms = boot_ms;
  global.alt = static_cast<std::int32_t>(std::lround(readings.altitude_amsl_m * 1000));
  global.relative_alt = static_cast<std::int32_t>(std::lround((readings.altitude_amsl_m - options_.home_amsl_m) * 1000));
  global.hdg = UINT16_MAX;
  append(Encode(global, Header()));
}

VelocityCommand Px4Model::Command() const {
  if (mode_ == Px4Mode::kOffboard) return setpoint_;
  VelocityCommand climb;
  if (mode_ == Px4Mode::kTakeoff) {
    climb.vertical_mps = std::clamp(takeoff_target_amsl_m_ - altitude_amsl_m_, 0.0, options_.takeoff_climb_mps);
  }
  return climb;
}

}  // namespace retrace::sim_vehicle

#include <cmath>

#include "retrace/core/angles.h"
#include "retrace/core/telemetry.h"
#include "retrace/mavlink/autopilot_modes.h"
#include "retrace/mavlink/messages.h"
#include "retrace/mavlink/vehicle_link.h"

namespace retrace::mavlink {
namespace {

// A height beyond this is a broken sensor or a forged message, not a flight.
constexpr double kMaxPlausibleHeightM = 10000;

std::string Px4ModeName(std::uint32_t custom_mode) {
  static const char* kNames[] = {"",     "MANUAL",   "ALTCTL",     "POSCTL",   "AUTO",
                                 "ACRO", "OFFBOARD", "STABILIZED", "RATTITUDE"};
  // AUTO's sub-modes (bits 24-31), which tell Hold from Mission or Land.
  static const char* kAutoNames[] = {"",    "READY", "TAKEOFF", "LOITER",        "MISSION",
                                     "RTL", "LAND",  "",        "FOLLOW_TARGET", "PRECLAND"};
  const std::uint32_t main = Px4MainMode(custom_mode), sub = Px4SubMode(custom_mode);
  if (main < 1 || main > 8) return "PX4 mode " + std::to_string(main);
  if (main == kPx4MainAuto && sub >= 1 && sub <= 9 && *kAutoNames[sub]) return std::string("AUTO.") + kAutoNames[sub];
  return kNames[main];
}

std::string ArduCopterModeName(std::uint32_t mode) {
  switch (mode) {
    case 0: return "STABILIZE";
    case 2: return "ALT_HOLD";
    case 3: return "AUTO";
    case 4: return "GUIDED";
    case 5: return "LOITER";
    case 6: return "RTL";
    case 9: return "LAND";
    case 16: return "POSHOLD";
    default: return "ArduCopter mode " + std::to_string(mode);
  }
}

bool Plausible(double height_m) { return std::isfinite(height_m) && std::abs(height_m) < kMaxPlausibleHeightM; }

}  // namespace

const char* AutopilotFlavorName(AutopilotFlavor flavor) {
  switch (flavor) {
    case AutopilotFlavor::kPx4: return "PX4";
    case AutopilotFlavor::kArduPilot: return "ArduPilot";
    case AutopilotFlavor::kUnknown: break;
  }
  return "unknown autopilot";
}

const char* HeightSourceName(HeightSource source) {
  switch (source) {
    case HeightSource::kDistanceSensor: return "DISTANCE_SENSOR";
    case HeightSource::kAltitudeRelative: return "ALTITUDE.altitude_relative";
    case HeightSource::kLocalPosition: return "LOCAL_POSITION_NED";
    case HeightSource::kNone: break;
  }
  return "none";
}

Status VehicleLinkOptions::Check() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(heartbeat_period_s) || heartbeat_period_s > 1) {
    return Status::InvalidArgument("vehicle link: heartbeat_period_s must be in (0, 1] (MAVLink wants 1 Hz or more)");
  }
  if (!positive(link_timeout_s)) return Status::InvalidArgument("vehicle link: link_timeout_s must be > 0");
  if (!positive(heartbeat_timeout_s) || heartbeat_timeout_s < link_timeout_s) {
    return Status::InvalidArgument("vehicle link: heartbeat_timeout_s must be at least link_timeout_s");
  }
  if (!positive(telemetry_max_age_s)) return Status::InvalidArgument("vehicle link: telemetry_max_age_s must be > 0");
  if (!(min_setpoint_rate_hz >= 2 && min_setpoint_rate_hz <= 1000)) {
    return Status::InvalidArgument(
        "vehicle link: min_setpoint_rate_hz must be in [2, 1000] (PX4 leaves OFFBOARD "
        "below 2 Hz)");
  }
  return commands.Check();
}

VehicleTelemetry::VehicleTelemetry(const VehicleLinkOptions& options) : options_(options) {}

bool VehicleTelemetry::FromAutopilot(const Frame& frame) const {
  return heard_.target_sysid != 0 && frame.header.sysid == heard_.target_sysid &&
         frame.header.compid == heard_.target_compid;
}

void VehicleTelemetry::OnFrame(const Frame& frame, double now_s) {
  Heartbeat heartbeat;
  if (Decode(frame, &heartbeat)) {
    // The first autopilot heard is the vehicle; a ground station, another
    // companion, or a gimbal is not.
    const bool autopilot = heartbeat.autopilot != kMavAutopilotInvalid && heartbeat.type != kMavTypeGcs &&
                           heartbeat.type != kMavTypeOnboardController;
    if (heard_.target_sysid == 0 && autopilot) {
      heard_.target_sysid = frame.header.sysid;
      heard_.target_compid = frame.header.compid;
    }
    if (!FromAutopilot(frame)) return;
    heard_.flavor = heartbeat.autopilot == kMavAutopilotPx4             ? AutopilotFlavor::kPx4
                    : heartbeat.autopilot == kMavAutopilotArduPilotMega ? AutopilotFlavor::kArduPilot
                                                                        : AutopilotFlavor::kUnknown;
    heard_.armed = (heartbeat.base_mode & kModeFlagSafetyArmed) != 0;
    heard_.custom_mode = heartbeat.custom_mode;
    const bool px4 = heard_.flavor == AutopilotFlavor::kPx4;
    heard_.in_control_mode =
        px4 ? Px4MainMode(heartbeat.custom_mode) == kPx4MainOffboard
            : heard_.flavor == AutopilotFlavor::kArduPilot && heartbeat.custom_mode == kCopterGuided;
    heard_.mode = px4                                            ? Px4ModeName(heartbeat.custom_mode)
                  : heard_.flavor == AutopilotFlavor::kArduPilot ? ArduCopterModeName(heartbeat.custom_mode)
                                                                 : "mode " + std::to_string(heartbeat.custom_mode);
    heard_.last_heartbeat_s = now_s;
    heard_.last_heard_s = now_s;
    return;
  }
  if (!FromAutopilot(frame)) return;
  heard_.last_heard_s = now_s;
  Attitude attitude;
  DistanceSensor range;
  Altitude altitude;
  LocalPositionNed local;
  GlobalPositionInt global;
  ExtendedSysState extended;
  if (Decode(frame, &extended)) {
    if (extended.landed_state <= kLandedLanding) heard_.landed_state = extended.landed_state;
  } else if (Decode(frame, &global)) {
    // In double: a forged pair near the int32 limits must not overflow.
    const double home = (static_cast<double>(global.alt) - static_cast<double>(global.relative_alt)) / 1000.0;
    if (Plausible(home)) heard_.home_amsl_m = home;
  } else if (Decode(frame, &attitude)) {
    if (std::isfinite(attitude.yaw)) heading_ = {WrapDegrees360(attitude.yaw * 180.0 / M_PI), now_s};
  } else if (Decode(frame, &range)) {
    const double height = range.current_distance / 100.0;
    if (range.orientation == kMavSensorRotationPitch270 && range.current_distance >= range.min_distance &&
        range.current_distance <= range.max_distance && range.current_distance > 0) {
      heights_[static_cast<int>(HeightSource::kDistanceSensor)] = {height, now_s};
    }
  } else if (Decode(frame, &altitude)) {
    if (Plausible(altitude.altitude_relative)) {
      heights_[static_cast<int>(HeightSource::kAltitudeRelative)] = {altitude.altitude_relative, now_s};
    }
  } else if (Decode(frame, &local)) {
    if (Plausible(-local.z)) heights_[static_cast<int>(HeightSource::kLocalPosition)] = {-local.z, now_s};
    // Both parts or neither: half a forged velocity is not a velocity.
    if (IsPlausibleGroundSpeed(local.vx) && IsPlausibleGroundSpeed(local.vy)) {
      velocity_north_ = {local.vx, now_s};
      velocity_east_ = {local.vy, now_s};
    }
  }
}

VehicleState VehicleTelemetry::State(double now_s) const {
  VehicleState state = heard_;
  state.connected = heard_.last_heartbeat_s >= 0 && now_s - heard_.last_heard_s <= options_.link_timeout_s &&
                    now_s - heard_.last_heartbeat_s <= options_.heartbeat_timeout_s;
  const auto fresh = [&](const Reading& r) { return now_s - r.stamp_s <= options_.telemetry_max_age_s; };
  if (fresh(heading_)) state.heading_deg = heading_.value;
  for (HeightSource source :
       {HeightSource::kDistanceSensor, HeightSource::kAltitudeRelative, HeightSource::kLocalPosition}) {
    const Reading& r = heights_[static_cast<int>(source)];
    if (fresh(r)) {
      state.height_m = r.value;
      state.height_source = source;
      break;
    }
  }
  if (state.heading_deg && fresh(velocity_north_)) {
    double ahead = 0, right = 0;
    EastNorthToBody(*state.heading_deg, velocity_east_.value, velocity_north_.value, &ahead, &right);
    state.forward_speed_mps = ahead;
    state.lateral_speed_mps = right;
  }
  return state;
}

}  // namespace retrace::mavlink

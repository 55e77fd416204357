#pragma once

#include <cmath>
#include <limits>

namespace retrace {

// What the vehicle's sensors said when a frame was taken. Valid C++17, so
// that the ROS adapter (C++17) sees the same type.
struct Telemetry {
  double timestamp = 0;    // seconds, increasing
  double heading_deg = 0;  // magnetometer, compass degrees
  double altitude_m = 0;   // altimeter
  // Velocity over the ground in the body's frame, + ahead and + right,
  // from the vehicle's own estimate (optical flow, an autopilot's
  // estimator); NaN when the vehicle has none. RouteOdometer integrates the
  // forward part and GroundVelocityLoop holds both to the set-point: the
  // commanded speed cannot stand in, since wind adds to it and a replayed
  // recording never followed it.
  double forward_speed_mps = std::numeric_limits<double>::quiet_NaN();
  double lateral_speed_mps = std::numeric_limits<double>::quiet_NaN();
};

// A ground speed beyond this is a broken estimate, not a small drone: it
// counts as none (Navigator, RepeatEngine).
inline constexpr double kMaxGroundSpeedMps = 50;
// A ground-speed reading that can be flown on: a number, within the limit.
inline bool IsPlausibleGroundSpeed(double speed_mps) {
  return std::isfinite(speed_mps) && std::abs(speed_mps) <= kMaxGroundSpeedMps;
}

}  // namespace retrace

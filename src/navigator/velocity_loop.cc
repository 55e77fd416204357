#include "retrace/navigator/velocity_loop.h"

#include <algorithm>
#include <cmath>

#include "retrace/core/angles.h"

namespace retrace {

Status VelocityGains::Check() const {
  if (!(yaw_per_s >= 0) || !(climb_per_s >= 0)) return Status::InvalidArgument("velocity gains must be >= 0");
  if (!(max_yaw_rate_dps > 0) || !(max_climb_mps > 0)) {
    return Status::InvalidArgument("velocity limits must be > 0");
  }
  return Status::Ok();
}

VelocityCommand ToVelocityCommand(double desired_heading_deg, double desired_height_m, double forward_mps,
                                  const Telemetry& telemetry, const VelocityGains& gains, double lateral_mps) {
  VelocityCommand command;
  if (!std::isfinite(telemetry.heading_deg) || !std::isfinite(telemetry.altitude_m) ||
      !std::isfinite(desired_heading_deg) || !std::isfinite(desired_height_m) || !std::isfinite(forward_mps) ||
      !std::isfinite(lateral_mps)) {
    return command;
  }
  command.forward_mps = forward_mps;
  command.lateral_mps = lateral_mps;
  command.yaw_rate_dps =
      std::clamp(gains.yaw_per_s * AngleDifferenceDegrees(desired_heading_deg, telemetry.heading_deg),
                 -gains.max_yaw_rate_dps, gains.max_yaw_rate_dps);
  command.vertical_mps = std::clamp(gains.climb_per_s * (desired_height_m - telemetry.altitude_m), -gains.max_climb_mps,
                                    gains.max_climb_mps);
  return command;
}

}  // namespace retrace

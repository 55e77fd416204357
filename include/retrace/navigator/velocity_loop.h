#pragma once

#include "retrace/core/status.h"
#include "retrace/core/telemetry.h"
#include "retrace/core/velocity_command.h"

namespace retrace {

// From a desired heading and height (Eq. 14, 17) to the velocity set-point
// a quadrotor's inner loop takes: proportional yaw rate and climb rate,
// the forward and sideways speeds as the repeat engine chose them. The navigator computes
// it, so every vehicle flies the same loop. Valid C++17.
struct VelocityGains {
  double yaw_per_s = 1.5;    // deg/s of yaw rate per degree of heading error
  double climb_per_s = 1.0;  // m/s of climb per metre of height error
  double max_yaw_rate_dps = 90;
  double max_climb_mps = 1;
  Status Check() const;
};

// Zero (hover) when the telemetry is not finite: never act on numbers that
// are not there.
VelocityCommand ToVelocityCommand(double desired_heading_deg, double desired_height_m, double forward_mps,
                                  const Telemetry& telemetry, const VelocityGains& gains = {}, double lateral_mps = 0);

}  // namespace retrace

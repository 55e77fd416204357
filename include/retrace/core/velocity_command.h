#pragma once

namespace retrace {

// The set-point every vehicle retrace flies takes: body-frame velocities
// and a yaw rate, as the AR.Drone's inner loop, the simulator's quadrotor
// and an autopilot's offboard mode accept them. All zero = hover. Valid
// C++17 (the ROS adapter includes it).
struct VelocityCommand {
  double forward_mps = 0;
  double lateral_mps = 0;   // + = right
  double vertical_mps = 0;  // + = up
  double yaw_rate_dps = 0;  // + = clockwise (compass headings grow clockwise)
};

}  // namespace retrace

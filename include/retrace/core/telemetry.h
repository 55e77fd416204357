#pragma once

namespace retrace {

// What the vehicle's sensors said when a frame was taken. Valid C++17, so
// that the ROS adapter (C++17) sees the same type.
struct Telemetry {
  double timestamp = 0;    // seconds, increasing
  double heading_deg = 0;  // magnetometer, compass degrees
  double altitude_m = 0;   // altimeter
};

}  // namespace retrace

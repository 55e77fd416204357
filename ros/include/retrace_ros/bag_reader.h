// Reading a recorded ROS flight: camera frames with the heading and
// altitude recorded around them. ROS-free and valid C++17 (see
// ros/src/navigator.h for why), so that both the ROS side and the C++20
// CLI include it.
#pragma once

#include <functional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace::ros_adapter {

struct BagImportOptions {
  std::string bag;
  std::string image_topic = "ardrone/front/image_raw";  // sensor_msgs/Image or CompressedImage
  std::string heading_topic = "ardrone/imu";            // sensor_msgs/Imu or std_msgs/Float64 (degrees)
  std::string altitude_topic = "sonar_height";          // sensor_msgs/Range or std_msgs/Float64 (metres)
  // A frame whose newest heading or altitude is older than this is skipped.
  double max_telemetry_age_s = 0.5;
  Status Check() const;
};

struct BagFrame {
  cv::Mat grey;       // 8-bit
  double time_s = 0;  // the bag's receive time: one clock for all three topics
  double heading_deg = 0;
  double altitude_m = 0;
};

struct BagReadCallbacks {
  // Each usable frame in time order; an error status stops the reading.
  std::function<Status(const BagFrame&)> frame;
  // A camera message that could not be used, and why.
  std::function<void(const std::string& reason)> skip;
  // (camera messages read, camera messages in the bag)
  std::function<void(int, int)> progress;
};

// Missing bag, a bag rosbag cannot read, a topic with no messages or of
// the wrong type: an error naming it.
Status ReadBagFrames(const BagImportOptions& options, const BagReadCallbacks& callbacks);

}  // namespace retrace::ros_adapter

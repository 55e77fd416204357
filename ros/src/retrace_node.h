// retrace_node: the ROS 1 adapter around retrace::Navigator (Fig. 19 of the seed
// paper: image feedback in, velocity commands out). The callbacks only
// store the newest frame and telemetry; one worker thread processes the
// newest frame and drops the ones it could not get to, so a slow frame
// never queues the next ones behind it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/Range.h>
#include <std_msgs/Float64.h>
#include <std_srvs/Trigger.h>

#include "ros/src/navigator_tuning.h"  // C++17-clean: the only way in to retrace

namespace retrace::ros_adapter {

// Topic names and types; the defaults follow the AR.Drone driver
// (ardrone_autonomy): front camera, IMU, sonar height, cmd_vel.
struct NodeParams {
  std::string image_topic = "ardrone/front/image_raw";
  bool compressed = false;  // subscribe to IMAGE_TOPIC/compressed (sensor_msgs/CompressedImage)
  std::string heading_topic = "ardrone/imu";
  std::string heading_type = "imu";  // "imu" (orientation) or "float64" (compass degrees)
  std::string altitude_topic = "sonar_height";
  std::string altitude_type = "range";  // "range" or "float64" (metres)
  // Optional: the vehicle's velocity over the ground in its body frame
  // (geometry_msgs/TwistStamped, REP 103), e.g. MAVROS's
  // local_position/velocity_body. Empty: none, and the navigator's ground
  // velocity loop and the route odometer rest.
  std::string ground_velocity_topic;
  std::string cmd_vel_topic = "cmd_vel";
  // geometry_msgs/TwistStamped instead of Twist (MAVROS's
  // setpoint_velocity/cmd_vel with a body frame id; docs/ros.md).
  bool twist_stamped = false;
  std::string cmd_vel_frame_id = "base_link";
  std::string route;          // route file for teach and repeat
  std::string mode = "idle";  // at start-up: "idle", "teach" or "repeat"
  bool overwrite = false;     // teach: replace an existing route file
  NavigatorTuning navigator;
  // Teaching or repeating with no camera frame for this long (wall clock):
  // an error status naming the topic, and in repeat a hover command, once
  // per period until frames come back.
  double frame_timeout_s = 2.0;
};

// Reads the node's private parameters (~image_topic, ~route, ...); says
// what is wrong with a bad value.
Status ReadParams(const ros::NodeHandle& private_node, NodeParams* params);

class RetraceNode {
 public:
  RetraceNode(ros::NodeHandle node, ros::NodeHandle private_node, NodeParams params);
  ~RetraceNode();
  RetraceNode(const RetraceNode&) = delete;
  RetraceNode& operator=(const RetraceNode&) = delete;

  // Subscribes, advertises and starts the worker; then the start-up mode.
  Status Start();

 private:
  struct Frame {
    cv::Mat image;
    ros::Time stamp;
  };
  void OnImage(const sensor_msgs::ImageConstPtr& message);
  void OnCompressed(const sensor_msgs::CompressedImageConstPtr& message);
  template <class Message>
  void Receive(const Message& message);
  void Offer(Frame frame);
  void Work();
  void Process(const Frame& frame);
  void PublishCommand(const VelocityCommand& command, const ros::Time& stamp);
  void PublishHover();
  void CheckFramesArrive();
  void PublishStatus(const FrameResult& result, double latency_ms, double processing_ms);
  void PublishError(const std::string& message);
  void PublishDebugImage(const Frame& frame, const FrameResult& result);
  bool Service(const char* name, const std::function<Status()>& action, std_srvs::Trigger::Response& response);

  ros::NodeHandle node_, private_node_;
  NodeParams params_;
  std::unique_ptr<Navigator> navigator_;  // made by ReadParams' tuning; never null after construction
  image_transport::ImageTransport transport_;
  image_transport::Subscriber image_subscriber_;
  ros::Subscriber compressed_subscriber_, heading_subscriber_, altitude_subscriber_, ground_velocity_subscriber_;
  ros::Publisher cmd_vel_, status_;
  image_transport::Publisher debug_image_;
  std::vector<ros::ServiceServer> services_;
  ros::WallTimer watchdog_;
  std::atomic<double> last_frame_wall_s_{0};

  std::mutex slot_mutex_;
  std::condition_variable slot_ready_;
  std::optional<Frame> slot_;  // the newest frame not yet processed
  bool stopping_ = false;
  std::thread worker_;
  std::atomic<long> frames_{0}, dropped_{0};
  int last_width_ = 0, last_height_ = 0;
  std::deque<double> latencies_ms_;  // for the median in the status
};

}  // namespace retrace::ros_adapter

// Message conversions shared by the node and the bag import.
#pragma once

#include <string>

#include <geometry_msgs/Quaternion.h>
#include <geometry_msgs/Twist.h>
#include <ros/time.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/core/velocity_command.h"

namespace retrace::ros_adapter {

// REP 103 orientation (yaw counter-clockwise from east) to a compass
// heading (clockwise from north), as the route stores it.
double CompassFromImu(const sensor_msgs::Imu& imu);
// The inverse: a level orientation with that compass heading.
geometry_msgs::Quaternion OrientationFromCompass(double heading_deg);

// retrace's velocity (forward, right, up, compass-clockwise yaw rate in
// deg/s) as a body-frame REP 103 twist (forward, left, up, counter-clockwise
// in rad/s), the axes MAVROS and the AR.Drone driver expect.
geometry_msgs::Twist TwistFromCommand(const VelocityCommand& command);
// A body-frame REP 103 velocity over the ground (an optical-flow sensor's,
// MAVROS's local_position/velocity_body) as retrace's ahead and right
// speeds (Navigator::OnGroundVelocity).
void GroundVelocityFromTwist(const geometry_msgs::Twist& twist, double* forward_mps, double* right_mps);

// A frame as the feature engine takes it: 8-bit grey or BGR; a message it
// cannot read is an error naming the encoding.
Status FrameFromMessage(const sensor_msgs::Image& message, cv::Mat* image);
Status FrameFromMessage(const sensor_msgs::CompressedImage& message, cv::Mat* image);
// An 8-bit grey frame as a mono8 image message.
sensor_msgs::Image MessageFromGrey(const cv::Mat& grey, const ros::Time& stamp, const std::string& frame_id = "");

}  // namespace retrace::ros_adapter

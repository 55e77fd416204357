// Message conversions shared by the node and the bag import.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include "retrace/core/status.h"

namespace retrace::ros_adapter {

// REP 103 orientation (yaw counter-clockwise from east) to a compass
// heading (clockwise from north), as the route stores it.
double CompassFromImu(const sensor_msgs::Imu& imu);

// A frame as the feature engine takes it: 8-bit grey or BGR; a message it
// cannot read is an error naming the encoding.
Status FrameFromMessage(const sensor_msgs::Image& message, cv::Mat* image);
Status FrameFromMessage(const sensor_msgs::CompressedImage& message, cv::Mat* image);

}  // namespace retrace::ros_adapter

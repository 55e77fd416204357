#include "retrace_ros/bag_reader.h"

#include <filesystem>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Range.h>
#include <std_msgs/Float64.h>
#include <opencv2/imgproc.hpp>

#include "ros/src/conversions.h"

namespace retrace::ros_adapter {

Status BagImportOptions::Check() const {
  if (bag.empty()) return Status::InvalidArgument("bag import: no bag file given");
  if (image_topic.empty() || heading_topic.empty() || altitude_topic.empty()) {
    return Status::InvalidArgument("bag import: the image, heading and altitude topics must all be named");
  }
  if (!(max_telemetry_age_s > 0)) return Status::InvalidArgument("bag import: max_telemetry_age_s must be > 0");
  return Status::Ok();
}

Status ReadBagFrames(const BagImportOptions& options, const BagReadCallbacks& callbacks) {
  Status status = options.Check();
  if (!status.ok()) return status;
  if (!std::filesystem::exists(options.bag)) return Status::NotFound("no such bag file: " + options.bag);
  rosbag::Bag bag;
  try {
    bag.open(options.bag, rosbag::bagmode::Read);
  } catch (const std::exception& e) {
    return Status::CorruptData(options.bag + " is not a ROS bag rosbag can read: " + e.what());
  }
  try {
    rosbag::View images(bag, rosbag::TopicQuery(options.image_topic));
    const int total = static_cast<int>(images.size());
    if (total == 0) return Status::NotFound(options.bag + " has no messages on " + options.image_topic);
    for (const std::string& topic : {options.heading_topic, options.altitude_topic}) {
      if (rosbag::View(bag, rosbag::TopicQuery(topic)).size() == 0) {
        return Status::NotFound(options.bag + " has no messages on " + topic);
      }
    }
    rosbag::View view(bag, rosbag::TopicQuery({options.image_topic, options.heading_topic, options.altitude_topic}));
    double heading = 0, heading_time = -1, altitude = 0, altitude_time = -1;
    int frames = 0;
    auto skip = [&](const std::string& reason) {
      if (callbacks.skip) callbacks.skip(reason);
    };
    for (const rosbag::MessageInstance& m : view) {
      const double t = m.getTime().toSec();
      if (m.getTopic() == options.heading_topic) {
        if (auto imu = m.instantiate<sensor_msgs::Imu>()) {
          heading = CompassFromImu(*imu);
        } else if (auto degrees = m.instantiate<std_msgs::Float64>()) {
          heading = degrees->data;
        } else {
          return Status::InvalidArgument(options.heading_topic + " holds " + m.getDataType() +
                                         "; a heading is sensor_msgs/Imu or std_msgs/Float64");
        }
        heading_time = t;
        continue;
      }
      if (m.getTopic() == options.altitude_topic) {
        if (auto range = m.instantiate<sensor_msgs::Range>()) {
          altitude = range->range;
        } else if (auto metres = m.instantiate<std_msgs::Float64>()) {
          altitude = metres->data;
        } else {
          return Status::InvalidArgument(options.altitude_topic + " holds " + m.getDataType() +
                                         "; an altitude is sensor_msgs/Range or std_msgs/Float64");
        }
        altitude_time = t;
        continue;
      }
      ++frames;
      if (callbacks.progress) callbacks.progress(frames, total);
      cv::Mat frame;
      if (auto image = m.instantiate<sensor_msgs::Image>()) {
        status = FrameFromMessage(*image, &frame);
      } else if (auto compressed = m.instantiate<sensor_msgs::CompressedImage>()) {
        status = FrameFromMessage(*compressed, &frame);
      } else {
        return Status::InvalidArgument(options.image_topic + " holds " + m.getDataType() +
                                       "; frames are sensor_msgs/Image or CompressedImage");
      }
      if (!status.ok()) {
        skip(status.message());
        continue;
      }
      if (heading_time < 0 || altitude_time < 0 || t - heading_time > options.max_telemetry_age_s ||
          t - altitude_time > options.max_telemetry_age_s) {
        skip("no heading or altitude within " + std::to_string(options.max_telemetry_age_s) + " s of the frame");
        continue;
      }
      if (frame.channels() == 3) {
        cv::Mat grey;
        cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
        frame = grey;
      }
      status = callbacks.frame ? callbacks.frame({frame, t, heading, altitude}) : Status::Ok();
      if (!status.ok()) return status;
    }
  } catch (const std::exception& e) {
    return Status::CorruptData(options.bag + ": " + e.what());
  }
  return Status::Ok();
}

}  // namespace retrace::ros_adapter

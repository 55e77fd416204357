#include "ros/src/conversions.h"

#include <cmath>

#include <cv_bridge/cv_bridge.h>
#include <opencv2/imgcodecs.hpp>

#include "retrace/core/image.h"
#include "retrace/core/image_header.h"
#include "retrace/core/jpeg.h"

namespace retrace::ros_adapter {

double CompassFromImu(const sensor_msgs::Imu& imu) {
  const auto& q = imu.orientation;
  const double yaw = std::atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
  const double heading = std::fmod(90 - yaw * 180 / M_PI, 360.0);
  return heading < 0 ? heading + 360 : heading;
}

geometry_msgs::Quaternion OrientationFromCompass(double heading_deg) {
  const double yaw = (90 - heading_deg) * M_PI / 180;
  geometry_msgs::Quaternion q;
  q.w = std::cos(yaw / 2);
  q.z = std::sin(yaw / 2);
  return q;
}

sensor_msgs::Image MessageFromGrey(const cv::Mat& grey, const ros::Time& stamp, const std::string& frame_id) {
  std_msgs::Header header;
  header.stamp = stamp;
  header.frame_id = frame_id;
  sensor_msgs::Image message;
  cv_bridge::CvImage(header, "mono8", grey).toImageMsg(message);
  return message;
}

// The declared size against the bytes the message holds, before cv_bridge
// builds a cv::Mat over them (a forged height x step would read past the
// data or allocate gigabytes).
Status CheckDeclaredSize(const sensor_msgs::Image& message) {
  const std::uint64_t width = message.width, height = message.height, step = message.step;
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  // Empty, or more pixels than retrace accepts.
  const Status pixels = CheckImagePixels(static_cast<std::int64_t>(width), static_cast<std::int64_t>(height),
                                         kMaxImagePixels, "camera frame");
  if (!pixels.ok()) return pixels;
  if (step < width || step * height > message.data.size()) {
    return Status::InvalidArgument("camera frame of " + size + " pixels, step " + std::to_string(step) + ", but " +
                                   std::to_string(message.data.size()) + " bytes of data");
  }
  return Status::Ok();
}

Status FrameFromMessage(const sensor_msgs::Image& message, cv::Mat* image) {
  const Status declared = CheckDeclaredSize(message);
  if (!declared.ok()) return declared;
  try {
    const bool grey = message.encoding == "mono8";
    // A copy: the frame outlives the message on the worker thread.
    *image = cv_bridge::toCvCopy(message, grey ? "mono8" : "bgr8")->image;
    return Status::Ok();
  } catch (const std::exception& e) {  // cv_bridge::Exception, cv::Exception, std::bad_alloc ...
    return Status::InvalidArgument("camera frame with encoding '" + message.encoding + "' cannot be read: " + e.what());
  }
}

geometry_msgs::Twist TwistFromCommand(const VelocityCommand& command) {
  geometry_msgs::Twist twist;
  twist.linear.x = command.forward_mps;
  twist.linear.y = -command.lateral_mps;  // REP 103: + = left
  twist.linear.z = command.vertical_mps;
  twist.angular.z = -command.yaw_rate_dps * M_PI / 180;  // REP 103: counter-clockwise positive
  return twist;
}

void GroundVelocityFromTwist(const geometry_msgs::Twist& twist, double* forward_mps, double* right_mps) {
  *forward_mps = twist.linear.x;
  *right_mps = -twist.linear.y;  // REP 103's y is to the left
}

// The size the stream's header declares, checked before anything is
// decoded: a few kilobytes can declare gigapixels.
Status FrameFromMessage(const sensor_msgs::CompressedImage& message, cv::Mat* image) {
  image->release();
  const std::string what = "compressed camera frame (" + message.format + ")";
  ImageHeader header;
  Status status = ReadImageHeader(message.data.data(), message.data.size(), &header);
  if (status.ok()) status = CheckImagePixels(header.width, header.height, kMaxImagePixels, what);
  if (!status.ok()) return Status::InvalidArgument(what + ": " + status.message());
  if (header.format == ImageFormat::kJpeg) {
    // TurboJPEG, not imdecode: libjpeg pads a truncated frame with grey
    // and calls it a warning, and a half frame must never be flown on.
    status = DecodeJpeg(message.data.data(), message.data.size(), image, true, kMaxImagePixels);
    return status.ok() ? status : Status::InvalidArgument(what + ": " + status.message());
  }
  try {
    *image = cv::imdecode(message.data, cv::IMREAD_GRAYSCALE);
  } catch (const std::exception&) {
    image->release();
  }
  if (image->empty()) return Status::InvalidArgument(what + " cannot be decoded");
  return Status::Ok();
}

}  // namespace retrace::ros_adapter

// The adapter's message checks, without a ROS graph: forged sizes and
// image bombs in camera messages must be refused before cv_bridge or a
// decoder allocates what they claim (issue 20).
#include "ros/src/conversions.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace retrace::ros_adapter {
namespace {

sensor_msgs::CompressedImage Compressed(const std::string& extension, const cv::Mat& image) {
  sensor_msgs::CompressedImage message;
  message.format = extension.substr(1);
  EXPECT_TRUE(cv::imencode(extension, image, message.data));
  return message;
}

TEST(CompressedFrame, DecodesARealFrame) {
  cv::Mat frame;
  ASSERT_TRUE(FrameFromMessage(Compressed(".png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(5))), &frame).ok());
  EXPECT_EQ(frame.size(), cv::Size(64, 48));
}

TEST(CompressedFrame, AnImageBombIsRefusedFromItsHeader) {
  // A 16x16 PNG whose IHDR declares 60000 x 60000: 3.6 GP from 70 bytes.
  sensor_msgs::CompressedImage bomb = Compressed(".png", cv::Mat(16, 16, CV_8UC1, cv::Scalar(5)));
  for (int at : {16, 20}) {
    bomb.data[at] = 0;
    bomb.data[at + 1] = 0;
    bomb.data[at + 2] = 0xEA;
    bomb.data[at + 3] = 0x60;
  }
  cv::Mat frame;
  const Status status = FrameFromMessage(bomb, &frame);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("60000x60000"), std::string::npos) << status.message();
  EXPECT_TRUE(frame.empty());
  sensor_msgs::CompressedImage garbage;
  garbage.format = "jpeg";
  garbage.data = {1, 2, 3};
  EXPECT_FALSE(FrameFromMessage(garbage, &frame).ok());
}

TEST(CompressedFrame, ATruncatedJpegIsRefusedNotPaddedWithGrey) {
  cv::Mat scene(96, 128, CV_8UC1);
  cv::randu(scene, 0, 255);
  sensor_msgs::CompressedImage message = Compressed(".jpg", scene);
  cv::Mat frame;
  ASSERT_TRUE(FrameFromMessage(message, &frame).ok());
  EXPECT_EQ(frame.size(), scene.size());
  message.data.resize(message.data.size() * 2 / 3);  // the rest of the frame never arrived
  const Status status = FrameFromMessage(message, &frame);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("truncated"), std::string::npos) << status.message();
  EXPECT_TRUE(frame.empty());
}

TEST(Twist, IsRep103BodyFrame) {
  const geometry_msgs::Twist twist = TwistFromCommand({1.0, 0.5, -0.25, 90.0});
  EXPECT_DOUBLE_EQ(twist.linear.x, 1.0);
  EXPECT_DOUBLE_EQ(twist.linear.y, -0.5) << "retrace's right is ROS's -y";
  EXPECT_DOUBLE_EQ(twist.linear.z, -0.25);
  EXPECT_NEAR(twist.angular.z, -M_PI / 2, 1e-12) << "a clockwise turn is a negative ROS yaw rate";
}

TEST(Twist, AGroundVelocityIsReadInTheSameAxes) {
  geometry_msgs::Twist twist;
  twist.linear.x = 0.8;
  twist.linear.y = 0.3;  // to the left
  double forward = 0, right = 0;
  GroundVelocityFromTwist(twist, &forward, &right);
  EXPECT_DOUBLE_EQ(forward, 0.8);
  EXPECT_DOUBLE_EQ(right, -0.3);
  const geometry_msgs::Twist back = TwistFromCommand({forward, right, 0, 0});
  EXPECT_DOUBLE_EQ(back.linear.y, twist.linear.y) << "the command's axes and the reading's agree";
}

TEST(RawFrame, AForgedSizeIsRefusedBeforeCvBridge) {
  sensor_msgs::Image message;
  message.encoding = "mono8";
  message.width = message.height = message.step = 65536;  // and no data
  cv::Mat frame;
  EXPECT_EQ(FrameFromMessage(message, &frame).code(), StatusCode::kInvalidArgument);
  message.width = message.step = 1u << 31;
  message.height = 2;
  EXPECT_EQ(FrameFromMessage(message, &frame).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace retrace::ros_adapter

#include "retrace/core/image.h"

#include <gtest/gtest.h>

namespace retrace {
namespace {

TEST(CheckImage8U, AcceptsGreyAndColour) {
  EXPECT_TRUE(CheckImage8U(cv::Mat(10, 10, CV_8UC1), 5, 5).ok());
  EXPECT_TRUE(CheckImage8U(cv::Mat(10, 10, CV_8UC3), 5, 5).ok());
  EXPECT_TRUE(CheckImage8U(cv::Mat(10, 10, CV_8UC4), 5, 5).ok());
}

TEST(CheckImage8U, ExplainsWhatIsWrong) {
  EXPECT_EQ(CheckImage8U(cv::Mat(), 1, 1, "frame").message(), "frame is empty");
  EXPECT_EQ(CheckImage8U(cv::Mat(10, 10, CV_32FC1), 1, 1).message(),
            "image has depth 32F; expected 8 bits per channel (CV_8U)");
  EXPECT_EQ(CheckImage8U(cv::Mat(10, 10, CV_8UC2), 1, 1).message(),
            "image has 2 channels; expected 1 (grey), 3 (BGR) or 4 (BGRA)");
  EXPECT_EQ(CheckImage8U(cv::Mat(10, 20, CV_8UC1), 30, 5).message(), "image is 20x10 pixels; at least 30x5 is needed");
}

TEST(AsGray8, ConvertsColourIntoTheBuffer) {
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::Mat buffer;
  const cv::Mat& grey = AsGray8(bgr, &buffer);
  EXPECT_EQ(grey.type(), CV_8UC1);
  EXPECT_EQ(&grey, &buffer);
  cv::Mat mono(4, 4, CV_8UC1, cv::Scalar(5));
  EXPECT_EQ(&AsGray8(mono, &buffer), &mono);
}

}  // namespace
}  // namespace retrace

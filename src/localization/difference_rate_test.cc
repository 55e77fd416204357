#include "retrace/localization/difference_rate.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "src/testing/test_data.h"

namespace retrace {
namespace {

cv::Mat Thumbnail(const cv::Mat& image) {
  cv::Mat t;
  EXPECT_TRUE(MakeDifferenceThumbnail(image, {}, &t).ok());
  return t;
}

TEST(DifferenceRate, IsOneForTheSameImageAndForABrightnessScale) {
  cv::Mat image(240, 320, CV_8U);
  cv::randu(image, 20, 120);
  const cv::Mat a = Thumbnail(image);
  EXPECT_NEAR(DifferenceRate(a, a), 1.0, 1e-6);
  cv::Mat brighter;
  image.convertTo(brighter, CV_8U, 2.0);
  EXPECT_NEAR(DifferenceRate(a, Thumbnail(brighter)), 1.0, 1e-4);
}

TEST(DifferenceRate, IsEq11) {
  // Two 8x8 thumbnails with a known correlation.
  cv::Mat r(8, 8, CV_32F, cv::Scalar(1)), c(8, 8, CV_32F, cv::Scalar(1));
  c(cv::Rect(0, 0, 8, 4)).setTo(3);
  // sum RC = 32 x 3 + 32 = 128; sum R^2 = 64; sum C^2 = 32 x 9 + 32 = 320.
  EXPECT_NEAR(DifferenceRate(r, c), 128.0 / std::sqrt(64.0 * 320.0), 1e-6);
}

TEST(DifferenceRate, DropsAsTheViewChanges) {
  const cv::Mat graf1 = testing::LoadOpenCvSample("graf1.png");
  const cv::Mat graf3 = testing::LoadOpenCvSample("graf3.png");
  if (graf1.empty() || graf3.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  const cv::Mat a = Thumbnail(graf1);
  cv::Mat shifted;
  cv::warpAffine(graf1, shifted, cv::Matx23d(1, 0, 30, 0, 1, 0), graf1.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  const double small_change = DifferenceRate(a, Thumbnail(shifted));
  const double big_change = DifferenceRate(a, Thumbnail(graf3));
  EXPECT_LT(small_change, 1.0);
  EXPECT_LT(big_change, small_change);
}

TEST(DifferenceRate, ExplainsMismatchedThumbnails) {
  cv::Mat a(8, 8, CV_32F, cv::Scalar(1)), b(16, 8, CV_32F, cv::Scalar(1));
  Status status;
  EXPECT_LT(DifferenceRate(a, b, &status), 0);
  EXPECT_NE(status.message().find("differ in size"), std::string::npos);
  cv::Mat bytes(8, 8, CV_8U, cv::Scalar(1));
  EXPECT_LT(DifferenceRate(a, bytes, &status), 0);
  cv::Mat t;
  EXPECT_FALSE(MakeDifferenceThumbnail(cv::Mat(), {}, &t).ok());
  DifferenceRateOptions tiny;
  tiny.thumbnail_width = 4;
  EXPECT_FALSE(tiny.Check().ok());
}

}  // namespace
}  // namespace retrace

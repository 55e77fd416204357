#include "retrace/navigator/frame_normalizer.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "src/testing/test_data.h"

namespace retrace {
namespace {

double MeanAbsoluteDifference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  return cv::mean(diff)[0];
}

TEST(FrameNormalizer, PassesAGreyFrameOfTheRouteSizeThroughWithoutACopy) {
  const cv::Mat grey = testing::BlurredNoise(64, 48, 1, 2);
  FrameNormalizer normalizer;
  cv::Mat out;
  ASSERT_TRUE(normalizer.Normalize(grey, 64, 48, &out).ok());
  EXPECT_EQ(out.data, grey.data);
  cv::Mat colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  ASSERT_TRUE(normalizer.Normalize(colour, 64, 48, &out).ok());
  EXPECT_EQ(out.type(), CV_8UC1);
  EXPECT_LT(MeanAbsoluteDifference(out, grey), 0.6) << "BGR to grey";
}

TEST(FrameNormalizer, MatchWidthCropsATallerViewAndPadsAWiderOne) {
  // The route's camera: 160x120. The scene is 320x320; a camera of the same
  // horizontal view sees all its columns, and rows in proportion.
  const cv::Mat scene = testing::BlurredNoise(320, 320, 2, 3);
  const cv::Mat route = scene.rowRange(40, 280);  // 320x240 -> 160x120
  cv::Mat route_frame;
  cv::resize(route, route_frame, {160, 120}, 0, 0, cv::INTER_AREA);
  FrameNormalizer normalizer;
  cv::Mat out;
  // Taller (320x320, 1:1): its middle rows are the route's view.
  ASSERT_TRUE(normalizer.Normalize(scene, 160, 120, &out).ok());
  ASSERT_EQ(out.size(), cv::Size(160, 120));
  EXPECT_LT(MeanAbsoluteDifference(out, route_frame), 1.0);
  // Wider (16:9, 320x180 of the middle rows): padded to 120 rows by its edge rows.
  const cv::Mat wide = scene.rowRange(70, 250);
  ASSERT_TRUE(normalizer.Normalize(wide, 160, 120, &out).ok());
  ASSERT_EQ(out.size(), cv::Size(160, 120));
  EXPECT_LT(MeanAbsoluteDifference(out.rowRange(15, 105), route_frame.rowRange(15, 105)), 1.0);
  for (int r = 0; r < 15; ++r) {
    EXPECT_EQ(cv::norm(out.row(r), out.row(15), cv::NORM_INF), 0) << "row " << r << " repeats the first row";
    EXPECT_EQ(cv::norm(out.row(119 - r), out.row(104), cv::NORM_INF), 0) << "row " << 119 - r;
  }
}

TEST(FrameNormalizer, MatchHeightAndStretchScaleTheOtherWays) {
  const cv::Mat scene = testing::BlurredNoise(400, 200, 3, 3);
  cv::Mat out;
  FrameNormalizerOptions options;
  options.fit = FrameFit::kMatchHeight;
  FrameNormalizer by_height(options);
  ASSERT_TRUE(by_height.Normalize(scene, 100, 100, &out).ok());
  cv::Mat middle;
  cv::resize(scene.colRange(100, 300), middle, {100, 100}, 0, 0, cv::INTER_AREA);
  EXPECT_LT(MeanAbsoluteDifference(out, middle), 1.0) << "the middle columns, scaled by height";
  options.fit = FrameFit::kStretch;
  FrameNormalizer stretch(options);
  ASSERT_TRUE(stretch.Normalize(scene, 100, 100, &out).ok());
  cv::Mat squeezed;
  cv::resize(scene, squeezed, {100, 100}, 0, 0, cv::INTER_AREA);
  EXPECT_EQ(cv::norm(out, squeezed, cv::NORM_INF), 0);
}

TEST(FrameNormalizer, RefusesWhatCannotBeFittedAndSaysWhy) {
  FrameNormalizer normalizer;
  cv::Mat out;
  const cv::Mat letterbox = testing::BlurredNoise(400, 50, 4, 2);  // 8:1 into 4:3
  const Status status = normalizer.Normalize(letterbox, 160, 120, &out);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("400x50"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find("160x120"), std::string::npos) << status.message();
  EXPECT_TRUE(out.empty());
  EXPECT_FALSE(normalizer.Normalize(cv::Mat(), 160, 120, &out).ok());
  EXPECT_FALSE(normalizer.Normalize(cv::Mat(10, 10, CV_32F), 160, 120, &out).ok());
  FrameNormalizerOptions options;
  options.min_coverage = 0;
  EXPECT_NE(options.Check().message().find("min_coverage"), std::string::npos);
  FrameFit fit = FrameFit::kStretch;
  ASSERT_TRUE(ParseFrameFit("match-height", &fit));
  EXPECT_EQ(fit, FrameFit::kMatchHeight);
  EXPECT_FALSE(ParseFrameFit("fill", &fit));
}

}  // namespace
}  // namespace retrace

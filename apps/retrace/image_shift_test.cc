#include "apps/retrace/image_shift.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "apps/retrace/heading_registration.h"
#include "src/testing/test_data.h"

namespace retrace::cli {
namespace {

cv::Mat Scene(int width, int height) { return testing::BlurredNoise(width, height, 3, 6.0); }

// The view of `world` from a camera whose picture of it moved by (dx, dy).
cv::Mat View(const cv::Mat& world, int dx, int dy, int width, int height) {
  const int x0 = (world.cols - width) / 2 - dx, y0 = (world.rows - height) / 2 - dy;
  return world(cv::Rect(x0, y0, width, height)).clone();
}

TEST(ShiftCurve, PeaksAtTheSceneShift) {
  const cv::Mat world = Scene(1200, 600);
  const cv::Mat a = View(world, 0, 0, 800, 300);
  for (const auto& [dx, dy] : {std::pair{40, 0}, std::pair{-150, 12}, std::pair{200, -20}}) {
    ShiftCurve curve;
    ASSERT_TRUE(ComputeShiftCurve(a, View(world, dx, dy, 800, 300), ImageShiftOptions{}, &curve).ok());
    ASSERT_FALSE(curve.empty());
    EXPECT_NEAR(curve.Peak(), dx, 4.5) << "dx " << dx << " dy " << dy;
    EXPECT_GT(curve.At(dx), 0.8);
  }
}

TEST(ShiftCurve, InterpolatesAndTreatsNegativeAndOutsideAsNoEvidence) {
  ShiftCurve curve;
  curve.dx = {-8, -4, 0, 4};
  curve.score = {-0.5, 0.2, 0.6, 0.1};
  EXPECT_NEAR(curve.At(-2), 0.4, 1e-12);
  EXPECT_EQ(curve.At(-8), 0);    // negative correlation
  EXPECT_EQ(curve.At(100), 0);   // outside the searched shifts
  EXPECT_EQ(curve.Peak(), 0);
  EXPECT_TRUE(std::isnan(ShiftCurve{}.Peak()));
}

TEST(ShiftCurve, RefusesMismatchedSizesAndBadOptions) {
  const cv::Mat world = Scene(400, 300);
  ShiftCurve curve;
  Status status = ComputeShiftCurve(world(cv::Rect(0, 0, 200, 100)), world(cv::Rect(0, 0, 210, 100)),
                                    ImageShiftOptions{}, &curve);
  EXPECT_NE(status.message().find("differ in size"), std::string::npos);
  ImageShiftOptions bad;
  bad.template_width = 1.0;
  status = ComputeShiftCurve(world, world, bad, &curve);
  EXPECT_NE(status.message().find("template_width"), std::string::npos);
  EXPECT_FALSE(ComputeShiftCurve(cv::Mat(), world, ImageShiftOptions{}, &curve).ok());
  EXPECT_TRUE(curve.empty());
}

TEST(EstimateShift, TheWholeImageOutvotesADenserWrongCluster) {
  // Six matches agree on a wrong -100 px, five on the true +40 px; the
  // whole image correlates best at +40.
  Detected a, b;
  std::vector<std::pair<int, int>> pairs;
  auto vote = [&](float dx) {
    a.points.emplace_back(300.0f, 100.0f);
    b.points.emplace_back(300.0f + dx, 102.0f);
    pairs.emplace_back(static_cast<int>(pairs.size()), static_cast<int>(pairs.size()));
  };
  for (float dx : {-103.0f, -101.0f, -100.0f, -100.0f, -99.0f, -97.0f}) vote(dx);
  for (float dx : {36.0f, 38.0f, 40.0f, 42.0f, 44.0f}) vote(dx);
  ShiftCurve image;
  for (int x = -200; x <= 200; x += 4) {
    image.dx.push_back(x);
    image.score.push_back(0.6 * std::exp(-std::pow((x - 40) / 30.0, 2)));
  }
  ShiftVoteOptions features_only;
  EXPECT_NEAR(EstimateShift(a, b, pairs, features_only, &image), -100, 1e-9);
  ShiftVoteOptions fused;
  fused.image_weight = 4;
  EXPECT_NEAR(EstimateShift(a, b, pairs, fused, &image), 40, 1e-9);
  // Without any match the whole image still answers.
  EXPECT_NEAR(EstimateShift(a, b, {}, fused, &image), 40, 1);
  EXPECT_TRUE(std::isnan(EstimateShift(a, b, {}, features_only, &image)));
}

}  // namespace
}  // namespace retrace::cli

#include "retrace/heading/image_shift.h"

#include <cmath>
#include <cstdint>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "retrace/heading/heading_registration.h"
#include "retrace/heading/orientation_shift.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

cv::Mat Scene(int width, int height) { return testing::BlurredNoise(width, height, 3, 6.0); }

// The view of `world` from a camera whose picture of it moved by (dx, dy).
cv::Mat View(const cv::Mat& world, int dx, int dy, int width, int height) {
  const int x0 = (world.cols - width) / 2 - dx, y0 = (world.rows - height) / 2 - dy;
  return world(cv::Rect(x0, y0, width, height)).clone();
}

ImageShiftOptions IntensityOnly() {
  ImageShiftOptions options;
  options.ncc_weight = 1;
  options.orientation_weight = 0;
  options.sky_weight = 0;
  return options;
}

ImageShiftOptions OrientationOnly() {
  ImageShiftOptions options;
  options.sky_weight = 0;
  return options;
}

TEST(ShiftCurve, PeaksAtTheSceneShift) {
  const cv::Mat world = Scene(1200, 600);
  const cv::Mat a = View(world, 0, 0, 800, 300);
  for (const ImageShiftOptions& options : {IntensityOnly(), OrientationOnly()}) {
    for (const auto& [dx, dy] : {std::pair{40, 0}, std::pair{-150, 12}, std::pair{200, -20}}) {
      ShiftCurve curve;
      ASSERT_TRUE(ComputeShiftCurve(a, View(world, dx, dy, 800, 300), options, &curve).ok());
      ASSERT_FALSE(curve.empty());
      // The orientation cells sit every 8 px of the full image.
      EXPECT_NEAR(curve.Peak(), dx, options.ncc_weight > 0 ? 4.5 : 8.5)
          << "dx " << dx << " dy " << dy << " ncc " << options.ncc_weight;
      EXPECT_GT(curve.At(dx), 0.6);
    }
  }
}

// Vertical bars `period` px apart, `thickness` wide, dark on bright.
cv::Mat Bars(int width, int height, int period, int thickness, bool vertical) {
  cv::Mat image(height, width, CV_8U, cv::Scalar(200));
  for (int p = period / 2; p < (vertical ? width : height); p += period) {
    if (vertical)
      image(cv::Rect(p, 0, thickness, height)).setTo(40);
    else
      image(cv::Rect(0, p, width, thickness)).setTo(40);
  }
  return image;
}

double BinShare(const OrientationGrid& grid, std::size_t bin) {
  double in_bin = 0, all = 0;
  for (std::size_t k = 0; k < grid.bins.size(); ++k) {
    const double s = cv::sum(grid.bins[k])[0];
    all += s;
    if (k == bin) in_bin = s;
  }
  return all > 0 ? in_bin / all : 0;
}

TEST(OrientationGrid, VotesEdgesIntoTheirOrientationAndIgnoresWhichSideIsBright) {
  const ImageShiftOptions options;
  // Horizontal bars: vertical gradients, 90 degrees, the centre of bin 4 of 9.
  const OrientationGrid horizontal = ComputeOrientationGrid(Bars(96, 64, 16, 4, false), options);
  ASSERT_EQ(horizontal.bins.size(), 9u);
  EXPECT_EQ(horizontal.cols(), (96 - 8) / 4 + 1);
  EXPECT_EQ(horizontal.rows(), (64 - 8) / 4 + 1);
  EXPECT_GT(BinShare(horizontal, 4), 0.99);
  // Vertical bars: horizontal gradients, 0 (= 180) degrees, between bins 8 and 0.
  const OrientationGrid vertical = ComputeOrientationGrid(Bars(96, 64, 16, 4, true), options);
  EXPECT_NEAR(BinShare(vertical, 0), 0.5, 0.01);
  EXPECT_NEAR(BinShare(vertical, 8), 0.5, 0.01);
  // A bright trunk before dark foliage and a dark trunk before snow: the
  // same cells.
  const cv::Mat scene = Scene(120, 80);
  cv::Mat inverted;
  cv::subtract(cv::Scalar(255), scene, inverted);
  const OrientationGrid normal = ComputeOrientationGrid(scene, options);
  const OrientationGrid flipped = ComputeOrientationGrid(inverted, options);
  ASSERT_EQ(normal.bins.size(), flipped.bins.size());
  for (std::size_t k = 0; k < normal.bins.size(); ++k) {
    EXPECT_LT(cv::norm(normal.bins[k], flipped.bins[k], cv::NORM_INF), 1e-3) << "bin " << k;
  }
  // Flat, saturated sky: no orientation at all.
  const OrientationGrid sky = ComputeOrientationGrid(cv::Mat(64, 64, CV_8U, cv::Scalar(255)), options);
  for (const cv::Mat& bin : sky.bins) EXPECT_EQ(cv::countNonZero(bin), 0);
}

TEST(OrientationGrid, ReusedScratchGivesTheGridOfFreshBuffers) {
  // A repeat keeps one scratch from frame to frame; a frame of another
  // size, or another frame, must not see what the last one left in it.
  const ImageShiftOptions options;
  OrientationScratch scratch;
  for (const cv::Mat& image : {Scene(120, 80), Bars(96, 64, 16, 4, true), Scene(160, 96), Scene(120, 80)}) {
    const OrientationGrid fresh = ComputeOrientationGrid(image, options);
    const OrientationGrid reused = ComputeOrientationGrid(image, options, &scratch);
    ASSERT_EQ(fresh.bins.size(), reused.bins.size());
    for (std::size_t k = 0; k < fresh.bins.size(); ++k) {
      ASSERT_EQ(fresh.bins[k].size(), reused.bins[k].size());
      EXPECT_EQ(cv::norm(fresh.bins[k], reused.bins[k], cv::NORM_INF), 0) << "bin " << k;
    }
  }
}

TEST(ShiftCurve, OrientationFindsTheShiftWhereTheContrastInverted) {
  // Winter: the summer scene moved by dx, every edge's contrast reversed
  // (dark trunks before snow instead of lit ones before foliage). Intensity
  // correlates negatively there, which the cue reads as no evidence.
  const cv::Mat world = Scene(1200, 600);
  const cv::Mat summer = View(world, 0, 0, 800, 300);
  for (const int dx : {-112, 64, 176}) {
    cv::Mat winter;
    cv::subtract(cv::Scalar(255), View(world, dx, 8, 800, 300), winter);
    ShiftCurve orientation, intensity;
    ASSERT_TRUE(ComputeShiftCurve(summer, winter, OrientationOnly(), &orientation).ok());
    ASSERT_TRUE(ComputeShiftCurve(summer, winter, IntensityOnly(), &intensity).ok());
    EXPECT_NEAR(orientation.Peak(), dx, 8.5) << "dx " << dx;
    EXPECT_GT(orientation.At(dx), 0.6);
    // At dx itself the best vertical shift is one that aligns nothing.
    EXPECT_LT(intensity.At(dx), 0.15);
    EXPECT_GT(std::abs(intensity.Peak() - dx), 35) << "dx " << dx;
  }
}

TEST(ShiftCurve, InterpolatesAndTreatsNegativeAndOutsideAsNoEvidence) {
  ShiftCurve curve;
  curve.dx = {-8, -4, 0, 4};
  curve.score = {-0.5, 0.2, 0.6, 0.1};
  EXPECT_NEAR(curve.At(-2), 0.4, 1e-12);
  EXPECT_EQ(curve.At(-8), 0);   // negative correlation
  EXPECT_EQ(curve.At(100), 0);  // outside the searched shifts
  EXPECT_EQ(curve.Peak(), 0);
  EXPECT_TRUE(std::isnan(ShiftCurve{}.Peak()));
}

TEST(ShiftCurve, RefusesMismatchedSizesAndBadOptions) {
  const cv::Mat world = Scene(400, 300);
  ShiftCurve curve;
  Status status =
      ComputeShiftCurve(world(cv::Rect(0, 0, 200, 100)), world(cv::Rect(0, 0, 210, 100)), ImageShiftOptions{}, &curve);
  EXPECT_NE(status.message().find("differ in size"), std::string::npos);
  ImageShiftOptions bad;
  bad.template_width = 1.0;
  status = ComputeShiftCurve(world, world, bad, &curve);
  EXPECT_NE(status.message().find("template_width"), std::string::npos);
  ImageShiftOptions negative_sky;
  negative_sky.sky_weight = -1;
  EXPECT_NE(ComputeShiftCurve(world, world, negative_sky, &curve).message().find("sky_weight"), std::string::npos);
  ImageShiftOptions silent;
  silent.orientation_weight = silent.ncc_weight = silent.sky_weight = 0;
  EXPECT_NE(silent.Check().message().find("not all 0"), std::string::npos);
  ImageShiftOptions sparse_cells;
  sparse_cells.orientation_stride = sparse_cells.orientation_cell + 1;
  EXPECT_NE(sparse_cells.Check().message().find("orientation_stride"), std::string::npos);
  ImageShiftOptions tiny_cells;
  tiny_cells.orientation_cell = 200;
  EXPECT_NE(ComputeShiftCurve(world, world, tiny_cells, &curve).message().find("orientation cells"), std::string::npos);
  EXPECT_FALSE(ComputeShiftCurve(cv::Mat(), world, ImageShiftOptions{}, &curve).ok());
  EXPECT_TRUE(curve.empty());
}

// Two "seasons" of one place: unrelated texture everywhere (foliage and
// snow), the same bright, flat gaps in the canopy, moved by dx.
cv::Mat Season(int seed, int dx, int width, int height) {
  cv::Mat image = testing::BlurredNoise(width, height, seed, 2.0);
  image = image * 0.6;  // texture stays below the sky's brightness
  for (const int gap : {150, 420, 610}) {
    const int left = gap + dx, gap_width = gap == 420 ? 70 : 30;
    const int depth = gap == 150 ? height / 3 : height / 2;
    image(cv::Rect(left, 0, gap_width, depth)).setTo(250);
  }
  return image;
}

TEST(SkyColumnProfile, CountsBrightFlatPixelsInTheTopPartOnly) {
  const int width = 64, height = 40;
  cv::Mat gray(height, width, CV_8U, cv::Scalar(90));
  gray(cv::Rect(0, 0, 16, height)).setTo(250);  // sky from top to bottom
  for (int y = 0; y < height; ++y) {            // bright but textured: snow on branches
    for (int x = 24; x < 40; ++x) gray.at<std::uint8_t>(y, x) = ((x + y) % 2) ? 255 : 150;
  }
  gray(cv::Rect(48, 30, 16, 10)).setTo(250);  // bright and flat, but below the top part
  ImageShiftOptions options;
  options.sky_top_fraction = 0.5;
  const std::vector<double> profile = SkyColumnProfile(gray, options);
  ASSERT_EQ(profile.size(), static_cast<std::size_t>(width));
  EXPECT_EQ(profile[5], 20);  // the top half's 20 rows
  EXPECT_EQ(profile[32], 0);
  EXPECT_EQ(profile[56], 0);
  EXPECT_EQ(profile[44], 0);  // plain ground
}

TEST(ShiftCurve, TheSkyFindsTheShiftWhereTheTextureChanged) {
  const int width = 800, height = 300;
  for (const int dx : {-120, 60, 160}) {
    const cv::Mat summer = Season(3, 0, width, height), winter = Season(11, dx, width, height);
    ImageShiftOptions with_sky;
    with_sky.sky_weight = 1;
    ShiftCurve curve;
    ASSERT_TRUE(ComputeShiftCurve(summer, winter, with_sky, &curve).ok());
    EXPECT_NEAR(curve.Peak(), dx, 8.5) << "dx " << dx;
    ImageShiftOptions without_sky;
    without_sky.sky_weight = 0;
    ShiftCurve plain;
    ASSERT_TRUE(ComputeShiftCurve(summer, winter, without_sky, &plain).ok());
    // The sky term is the only difference, at most its weight, and on its
    // own it peaks at the shift too.
    double best_sky = -1, best_sky_dx = 0;
    for (std::size_t k = 0; k < curve.dx.size(); ++k) {
      const double sky = curve.score[k] - std::max(0.0, plain.score[k]);
      EXPECT_GE(sky, -1e-9);
      EXPECT_LE(sky, with_sky.sky_weight + 1e-9);
      if (sky > best_sky) {
        best_sky = sky;
        best_sky_dx = curve.dx[k];
      }
    }
    EXPECT_NEAR(best_sky_dx, dx, 8.5) << "dx " << dx;
    EXPECT_GT(best_sky, 0.8);
  }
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
}  // namespace retrace

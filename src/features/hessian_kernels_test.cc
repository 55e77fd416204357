#include "src/features/hessian_kernels.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include "retrace/features/integral_image.h"

namespace retrace::internal {
namespace {

cv::Mat RandomImage(int width, int height, unsigned seed) {
  cv::Mat image(height, width, CV_8UC1);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> value(0, 255);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(value(rng));
  }
  return image;
}

TEST(HessianBoxes, ScaleLikeSurf) {
  const HessianBoxes nine = MakeHessianBoxes(9);
  // Dxx: whole 9x5 region minus 3x the middle 3x5 lobe.
  EXPECT_EQ(nine.dxx[0].x0, 0);
  EXPECT_EQ(nine.dxx[0].x1, 9);
  EXPECT_EQ(nine.dxx[0].y0, 2);
  EXPECT_EQ(nine.dxx[0].y1, 7);
  EXPECT_EQ(nine.dxx[1].x0, 3);
  EXPECT_EQ(nine.dxx[1].x1, 6);
  EXPECT_FLOAT_EQ(nine.dxx_norm, 1.0f / 15);
  EXPECT_FLOAT_EQ(nine.dxy_norm, 1.0f / 9);
  // Every SURF size keeps the three lobes equal (size / 3 wide each).
  for (int size : {15, 21, 27, 30, 54, 102, 198}) {
    const HessianBoxes b = MakeHessianBoxes(size);
    EXPECT_EQ(b.dxx[0].x1 - b.dxx[0].x0, size);
    EXPECT_EQ(3 * (b.dxx[1].x1 - b.dxx[1].x0), size);
    EXPECT_EQ(b.dyy[0].y1 - b.dyy[0].y0, size);
  }
}

TEST(HessianKernels, DeterminantIsScaleNormalised) {
  // A linear ramp has no second derivative; a quadratic bowl f = a x^2 has
  // Dxx = 2a at every scale once normalised by the lobe area.
  cv::Mat bowl(200, 200, CV_8UC1);
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 200; ++x) {
      const double d = x - 100;
      bowl.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::min(255.0, 0.5 * d * d));
    }
  }
  IntegralImage integral;
  ASSERT_TRUE(integral.Compute(bowl).ok());
  const float t9 = HessianTraceAt(integral.data(), integral.stride(), MakeHessianBoxes(9), 96, 96);
  const float t27 = HessianTraceAt(integral.data(), integral.stride(), MakeHessianBoxes(27), 87, 87);
  // Lobe averages of f = a x^2 give Dxx = 2 a w^2 for lobe width w = size / 3.
  EXPECT_NEAR(t9, 9.0f, 1.0f);
  EXPECT_NEAR(t27 / t9, 9.0f, 0.5f);
}

TEST(HessianKernels, SplitPhasesEqualsGather) {
  const cv::Mat image = RandomImage(203, 41, 11);
  IntegralImage integral;
  ASSERT_TRUE(integral.Compute(image).ok());
  for (const std::int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    SCOPED_TRACE(hwy::TargetName(target));
    std::vector<std::int32_t> storage[4];
    PhasedIntegral split =
        MakePhasedIntegral(integral.data(), integral.stride(), integral.width(), integral.height(), 1, &storage[0]);
    for (int level = 1; level < 4; ++level) {
      split = SplitPhases(split, integral.width(), integral.height(), &storage[level]);
      std::vector<std::int32_t> gathered_storage;
      const PhasedIntegral gathered = MakePhasedIntegral(integral.data(), integral.stride(), integral.width(),
                                                         integral.height(), 1 << level, &gathered_storage);
      ASSERT_EQ(split.step, 1 << level);
      for (int y = 0; y <= integral.height(); ++y) {
        for (int x = 0; x <= integral.width(); ++x) {
          ASSERT_EQ(*split.at(y, x), *gathered.at(y, x)) << "step " << split.step << " at " << x << "," << y;
          ASSERT_EQ(*split.at(y, x), integral.row(y)[x]);
        }
      }
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

// Every SIMD target Highway compiled must reproduce the scalar reference
// bit for bit, for every octave step (phase layouts) and a ragged width.
TEST(HessianKernels, EveryTargetMatchesScalarReference) {
  const cv::Mat image = RandomImage(203, 97, 7);
  IntegralImage integral;
  ASSERT_TRUE(integral.Compute(image).ok());
  int targets_checked = 0;
  for (const std::int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    ++targets_checked;
    SCOPED_TRACE(hwy::TargetName(target));
    ASSERT_STREQ(SimdTargetName(), hwy::TargetName(target)) << "dispatch did not follow the target";
    std::printf("checking SIMD target %s\n", SimdTargetName());
    for (int step : {1, 2, 4, 8}) {
      std::vector<std::int32_t> storage;
      const PhasedIntegral phased =
          MakePhasedIntegral(integral.data(), integral.stride(), integral.width(), integral.height(), step, &storage);
      // Each step meets a size it has a specialised kernel for (9 + 6 l) x step
      // and one it has not.
      for (int size : {9, 27, 30, 36, 66, 72}) {
        const HessianBoxes boxes = MakeHessianBoxes(size);
        const int count = 1 + (integral.width() - size) / step;
        std::vector<float> row(static_cast<std::size_t>(count));
        // Without and with the Dxy row cache, which carries combinations
        // from row to row down the frame as the detector does.
        DxyRowCache cache;
        for (DxyRowCache* use : {static_cast<DxyRowCache*>(nullptr), &cache}) {
          cache.Reset(size + 1, static_cast<std::size_t>(count));
          for (int y0 = 0; y0 + size <= integral.height(); y0 += step) {
            HessianDeterminantRow(phased, integral.data(), integral.stride(), boxes, y0, count, row.data(), use);
            for (int j = 0; j < count; ++j) {
              const float expected = HessianDeterminantAt(integral.data(), integral.stride(), boxes, j * step, y0);
              ASSERT_EQ(row[static_cast<std::size_t>(j)], expected)
                  << hwy::TargetName(target) << " step " << step << " size " << size << " at " << j << "," << y0
                  << (use ? " (cached)" : "");
            }
          }
        }
      }
    }
    // 3x3x3 maxima: random values with planted peaks, on a short row and on
    // one longer than the kernel's chunk of 64 vectors, with continuous
    // values and with a few levels only (ties are not maxima).
    for (const int width : {103, 2085}) {
      for (const bool quantised : {false, true}) {
        std::mt19937 rng(3);
        std::uniform_real_distribution<float> u(0, 1000);
        std::vector<float> values(9 * static_cast<std::size_t>(width));
        for (float& v : values) v = quantised ? std::floor(u(rng) / 250) * 250 : u(rng);
        const auto centre = [&](int j) -> float& { return values[4 * static_cast<std::size_t>(width) + j]; };
        for (int j = 5; j < width - 3; j += 9) centre(j) = 2000.0f + static_cast<float>(j);
        // Ties, which are not maxima: a plateau of two in the layer, and a
        // peak equalled by the scale below.
        for (int j = 1; j < width - 3; j += 9) centre(j) = centre(j + 1) = 3000.0f;
        for (int j = 8; j < width - 3; j += 9) centre(j) = values[static_cast<std::size_t>(width) + j] = 3000.0f;
        const float* rows[3][3];
        for (int s = 0; s < 3; ++s) {
          for (int dy = 0; dy < 3; ++dy) rows[s][dy] = values.data() + (s * 3 + dy) * width;
        }
        const float threshold = quantised ? 500.0f : 800.0f;
        std::vector<int> columns(static_cast<std::size_t>(width));
        const int found = LocalMaximaColumns(rows, 1, width - 1, threshold, columns.data());
        int expected = 0;
        for (int j = 1; j < width - 1; ++j) {
          if (IsLocalMaximum(rows, j, threshold)) {
            ASSERT_LT(expected, found) << hwy::TargetName(target) << " width " << width;
            EXPECT_EQ(columns[static_cast<std::size_t>(expected++)], j) << hwy::TargetName(target);
          }
        }
        EXPECT_EQ(found, expected) << hwy::TargetName(target) << " width " << width;
        EXPECT_GE(found, (width - 8) / 9);  // the planted peaks at least
      }
    }
  }
  hwy::SetSupportedTargetsForTest(0);
  EXPECT_GE(targets_checked, 2);
}

}  // namespace
}  // namespace retrace::internal

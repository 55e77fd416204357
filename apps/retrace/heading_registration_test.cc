#include "apps/retrace/heading_registration.h"

#include <cmath>

#include <gtest/gtest.h>

namespace retrace::cli {
namespace {

// Matched points whose horizontal shifts are `shifts` (one pair each).
double ShiftOf(const std::vector<double>& shifts, const ShiftVoteOptions& options) {
  Detected a, b;
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t i = 0; i < shifts.size(); ++i) {
    a.points.emplace_back(100.0f, 50.0f);
    b.points.emplace_back(static_cast<float>(100 + shifts[i]), 52.0f);
    pairs.emplace_back(static_cast<int>(i), static_cast<int>(i));
  }
  return EstimateShift(a, b, pairs, options);
}

TEST(EstimateShift, TheDensestWindowWinsOverScatteredOutliers) {
  ShiftVoteOptions options;
  options.refine = 0;
  const double shift = ShiftOf({-200, -120, 10, 12, 14, 15, 17, 150, 300}, options);
  EXPECT_NEAR(shift, (10 + 12 + 14 + 15 + 17) / 5.0, 1e-9);
}

TEST(EstimateShift, RefinementMovesAFlankWindowToTheSceneMedian) {
  // Parallax spreads the true shifts from 0 to 60 px, most of them near
  // the far end (0-16); a 20-px window finds that flank, and the median
  // of the votes within 40 px of it is the scene's shift.
  const std::vector<double> shifts = {0, 4, 8, 12, 16, 22, 28, 34, 40, 46, 52, 58, -300, 250};
  ShiftVoteOptions plain;
  plain.refine = 0;
  ShiftVoteOptions refined;
  refined.refine = 40;
  EXPECT_NEAR(ShiftOf(shifts, plain), 8, 1e-9);    // 0, 4, 8, 12, 16
  EXPECT_NEAR(ShiftOf(shifts, refined), 19, 1e-9);  // median of 0 ... 46 (within 8 +- 40)
}

TEST(EstimateShift, IgnoresVerticalOutliersAndSaysWhenNothingMatched) {
  ShiftVoteOptions options;
  EXPECT_TRUE(std::isnan(ShiftOf({}, options)));
  Detected a, b;
  a.points = {{0, 0}, {0, 0}};
  b.points = {{30, 0}, {-90, 200}};  // the second moved 200 px vertically
  const std::vector<std::pair<int, int>> pairs = {{0, 0}, {1, 1}};
  EXPECT_NEAR(EstimateShift(a, b, pairs, options), 30, 1e-9);
}

}  // namespace
}  // namespace retrace::cli

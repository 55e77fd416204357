#include "retrace/heading/heading_registration.h"

#include <cmath>
#include <cstdint>

#include <gtest/gtest.h>

namespace retrace {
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
  EXPECT_NEAR(ShiftOf(shifts, plain), 8, 1e-9);     // 0, 4, 8, 12, 16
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

TEST(EstimateShiftFromVotes, PooledMatchingsOutvoteEachOnesOwnWrongCluster) {
  // Two patterns describing the same keypoints: both match the scene's
  // true shift (40 px) three times, and each has its own denser cluster of
  // wrong matches, which alone would win. Wrong matches depend on the
  // pattern, right ones do not, so pooling the votes finds the scene.
  ShiftVoteOptions options;
  options.refine = 0;
  const std::vector<double> first = {39, 40, 41, -100, -101, -102, -103};
  const std::vector<double> second = {40, 41, 42, 200, 201, 202, 203};
  EXPECT_NEAR(ShiftOf(first, options), -101.5, 1e-9);
  EXPECT_NEAR(ShiftOf(second, options), 201.5, 1e-9);
  std::vector<double> pooled = first;
  pooled.insert(pooled.end(), second.begin(), second.end());
  EXPECT_NEAR(EstimateShiftFromVotes(pooled, options), (39 + 40 + 41 + 40 + 41 + 42) / 6.0, 1e-9);
  EXPECT_TRUE(std::isnan(EstimateShiftFromVotes({}, options)));
}

TEST(AppendVotes, AppendsTheHorizontalShiftsWithinTheVerticalLimit) {
  ShiftVoteOptions options;
  options.vertical_limit = 50;
  options.vertical_centre = VerticalCentre::kLevel;
  Detected a, b;
  a.points = {{10, 10}, {10, 10}, {10, 10}};
  b.points = {{25, 59.9f}, {-5, 60}, {70, -30}};  // vertical 49.9, 50 (rejected), -40
  std::vector<double> votes = {7};
  AppendVotes(a, b, {{0, 0}, {1, 1}, {2, 2}}, options, &votes);
  EXPECT_EQ(votes, (std::vector<double>{7, 15, 60}));
}

TEST(AppendVotes, MeasuresTheVerticalLimitFromTheDensestBandOfVerticalShifts) {
  // The second visit sees the scene 70 px lower (the camera pitched up):
  // four matches agree on that, one stray match is level.
  Detected a, b;
  a.points = {{100, 100}, {200, 100}, {300, 100}, {400, 100}, {500, 100}};
  b.points = {{130, 168}, {230, 170}, {330, 172}, {430, 170}, {510, 100}};
  const std::vector<std::pair<int, int>> pairs = {{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}};
  ShiftVoteOptions options;
  options.vertical_limit = 50;
  ASSERT_EQ(options.vertical_centre, VerticalCentre::kDensest) << "the default";
  EXPECT_NEAR(VerticalShiftCentre(a, b, pairs, options), 70, 1e-9);
  std::vector<double> votes;
  AppendVotes(a, b, pairs, options, &votes);
  EXPECT_EQ(votes, (std::vector<double>{30, 30, 30, 30})) << "the stray level match is the one dropped";
  EXPECT_NEAR(EstimateShift(a, b, pairs, options), 30, 1e-9);

  options.vertical_centre = VerticalCentre::kLevel;
  EXPECT_EQ(VerticalShiftCentre(a, b, pairs, options), 0);
  votes.clear();
  AppendVotes(a, b, pairs, options, &votes);
  EXPECT_EQ(votes, (std::vector<double>{10})) << "level keeps only the stray match";
  EXPECT_EQ(VerticalShiftCentre(a, b, {}, ShiftVoteOptions{}), 0) << "no pairs, no shift";
}

TEST(ShiftVoteOptions, NamesEveryMatchingSchemeAndRefusesWhatIsOutOfRange) {
  for (HeadingMatching m : {HeadingMatching::kRatio, HeadingMatching::kSymmetric, HeadingMatching::kMutual,
                            HeadingMatching::kMutualRatio}) {
    HeadingMatching parsed = HeadingMatching::kRatio;
    ASSERT_TRUE(ParseHeadingMatching(HeadingMatchingName(m), &parsed)) << HeadingMatchingName(m);
    EXPECT_EQ(parsed, m);
  }
  HeadingMatching untouched = HeadingMatching::kMutual;
  EXPECT_FALSE(ParseHeadingMatching("mutual_ratio", &untouched)) << "an unknown scheme is an error, not a default";
  EXPECT_EQ(untouched, HeadingMatching::kMutual);
  EXPECT_TRUE(ShiftVoteOptions{}.Check().ok());
  auto refused = [](void (*change)(ShiftVoteOptions*), const char* field) {
    ShiftVoteOptions options;
    change(&options);
    const Status status = options.Check();
    EXPECT_NE(status.message().find(field), std::string::npos) << field << ": " << status.message();
  };
  refused([](ShiftVoteOptions* o) { o->ratio = -1; }, "ratio");
  refused([](ShiftVoteOptions* o) { o->ratio = std::nan(""); }, "ratio");
  refused([](ShiftVoteOptions* o) { o->window = std::nan(""); }, "window");
  refused([](ShiftVoteOptions* o) { o->refine = -5; }, "refine");
  refused([](ShiftVoteOptions* o) { o->vertical_limit = 0; }, "vertical_limit");
  refused([](ShiftVoteOptions* o) { o->image_weight = -1; }, "image_weight");
}

TEST(MatchForHeading, MutualSchemesKeepOnlyCrossCheckedPairs) {
  // a0 and a1 both look most like b0; only a0 is b0's nearest.
  Detected a, b;
  a.descriptors = cv::Mat::zeros(2, 32, CV_8U);
  b.descriptors = cv::Mat::zeros(2, 32, CV_8U);
  a.descriptors.at<std::uint8_t>(1, 0) = 0x01;  // a1: 1 bit from b0
  b.descriptors.row(1).setTo(0xFF);             // b1: far from everything
  ShiftVoteOptions options;
  options.ratio = 1;
  options.matching = HeadingMatching::kRatio;
  EXPECT_EQ(MatchForHeading(a, b, options).size(), 2u);
  options.matching = HeadingMatching::kMutual;
  const auto mutual = MatchForHeading(a, b, options);
  ASSERT_EQ(mutual.size(), 1u);
  EXPECT_EQ(mutual[0], std::make_pair(0, 0));
}

}  // namespace
}  // namespace retrace

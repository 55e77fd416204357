#include "retrace/heading/grief_training.h"

#include <memory>

#include <gtest/gtest.h>

#include "retrace/features/fast_hessian.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

// One place seen twice, the second view's scene moved by `dx` px, the
// truth set to `truth`.
TrainingPair ShiftedPair(int dx, double truth) {
  const cv::Mat world = testing::BlurredNoise(900, 300, 5, 3.0);
  const cv::Mat a = world(cv::Rect(150, 20, 600, 260)).clone();
  const cv::Mat b = world(cv::Rect(150 - dx, 20, 600, 260)).clone();
  TrainingPair pair;
  pair.a = std::make_shared<IntegralImage>();
  pair.b = std::make_shared<IntegralImage>();
  EXPECT_TRUE(pair.a->Compute(a).ok());
  EXPECT_TRUE(pair.b->Compute(b).ok());
  FastHessianOptions detector_options;
  detector_options.max_keypoints = 400;
  FastHessianDetector detector(detector_options);
  detector.Detect(*pair.a, &pair.keypoints_a);
  detector.Detect(*pair.b, &pair.keypoints_b);
  pair.dx = truth;
  return pair;
}

TEST(PatternEnsemble, StartsWithTheGivenPatternThenDrawsFromTheSeedBase) {
  const std::vector<BriefPattern> ensemble = PatternEnsemble(DefaultBriefPattern(), 3, 40);
  ASSERT_EQ(ensemble.size(), 3u);
  EXPECT_EQ(ensemble[0], DefaultBriefPattern());
  EXPECT_EQ(ensemble[1], RandomBriefPattern(41));
  EXPECT_EQ(ensemble[2], RandomBriefPattern(42));
  EXPECT_NE(ensemble[1], ensemble[2]);
  EXPECT_EQ(PatternEnsemble(DefaultBriefPattern(), 1, 40).size(), 1u);
}

TEST(HeadingErrorRate, AnEnsembleScoresPairsLikeItsPooledVotes) {
  const std::vector<TrainingPair> right = {ShiftedPair(60, 60), ShiftedPair(-90, -90)};
  const std::vector<TrainingPair> wrong_truth = {ShiftedPair(60, -200)};
  GriefOptions options;
  const std::vector<BriefPattern> ensemble = PatternEnsemble(DefaultBriefPattern(), 3, kEnsembleSeedBase);
  EXPECT_EQ(HeadingErrorRate(right, ensemble, options), 0.0);
  EXPECT_EQ(HeadingErrorRate(wrong_truth, ensemble, options), 1.0);
  // One pattern as an ensemble of one is that pattern.
  EXPECT_EQ(HeadingErrorRate(right, std::vector<BriefPattern>{DefaultBriefPattern()}, options),
            HeadingErrorRate(right, DefaultBriefPattern(), options));
  EXPECT_EQ(HeadingErrorRate({}, ensemble, options), 0.0);
}

TEST(TrainGriefEnsemble, TrainsEveryStartWithItsOwnSeed) {
  const std::vector<TrainingPair> pairs = {ShiftedPair(60, 60)};
  GriefOptions options;
  options.generations = 2;
  const std::vector<BriefPattern> starts = PatternEnsemble(DefaultBriefPattern(), 2, kEnsembleSeedBase);
  const std::vector<GriefResult> members = TrainGriefEnsemble(pairs, starts, options);
  ASSERT_EQ(members.size(), 2u);
  for (const GriefResult& member : members) {
    EXPECT_TRUE(member.status.ok()) << member.status.ToString();
    EXPECT_EQ(member.error_rate_by_generation.size(), 3u);
  }
  // The second member is the same search as training its start alone with
  // the next seed.
  GriefOptions next = options;
  next.seed = options.seed + 1;
  EXPECT_EQ(members[1].pattern, TrainGriefPattern(pairs, starts[1], next).pattern);

  const std::vector<GriefResult> none = TrainGriefEnsemble(pairs, {}, options);
  ASSERT_EQ(none.size(), 1u);
  EXPECT_FALSE(none.front().status.ok());
  const std::vector<GriefResult> no_pairs = TrainGriefEnsemble({}, starts, options);
  EXPECT_FALSE(no_pairs.front().status.ok());
}

}  // namespace
}  // namespace retrace

#include "retrace/localization/sequential_localizer.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace retrace {
namespace {

// Scores like a localizer's: a peak at the true segment and its
// neighbours, noise elsewhere.
std::vector<double> Scores(int segments, int truth, std::mt19937_64& random) {
  std::uniform_real_distribution<double> noise(0, 8);
  std::vector<double> s(segments);
  for (int i = 0; i < segments; ++i) {
    s[i] = noise(random) + (i == truth ? 40 : std::abs(i - truth) == 1 ? 15 : 0);
  }
  return s;
}

std::vector<int> All(int n) {
  std::vector<int> v(n);
  for (int i = 0; i < n; ++i) v[i] = i;
  return v;
}

TEST(SequentialLocalizer, TracksAVehicleThatAdvances) {
  SequentialLocalizer hmm;
  ASSERT_TRUE(hmm.Reset(50).ok());
  std::mt19937_64 random(4);
  for (int frame = 0; frame < 100; ++frame) {
    const int truth = frame / 2;  // two frames per segment
    const SequentialUpdate u = hmm.Update(All(50), Scores(50, truth, random));
    ASSERT_TRUE(u.status.ok());
    if (frame >= 2) {
      EXPECT_EQ(u.best_segment, truth) << "frame " << frame;
    }
  }
}

TEST(SequentialLocalizer, OneBadFrameDoesNotThrowTheEstimate) {
  SequentialLocalizer hmm;
  ASSERT_TRUE(hmm.Reset(50).ok());
  std::mt19937_64 random(5);
  for (int frame = 0; frame < 10; ++frame) hmm.Update(All(50), Scores(50, 10, random));
  // A frame that, alone, points to the far end of the route.
  const SequentialUpdate bad = hmm.Update(All(50), Scores(50, 45, random));
  // The motion model lets it drift one segment on, never to the far end.
  EXPECT_LE(std::abs(bad.best_segment - 10), 1);
  const SequentialUpdate next = hmm.Update(All(50), Scores(50, 10, random));
  EXPECT_EQ(next.best_segment, 10);
}

TEST(SequentialLocalizer, RecoversFromAWrongStart) {
  // Kidnapping: the filter believes segment 0, the vehicle is at 30.
  SequentialLocalizer hmm;
  ASSERT_TRUE(hmm.ResetAt(50, 0).ok());
  std::mt19937_64 random(6);
  int recovered_after = -1;
  for (int frame = 0; frame < 20; ++frame) {
    if (hmm.Update(All(50), Scores(50, 30, random)).best_segment == 30) {
      recovered_after = frame + 1;
      break;
    }
  }
  ASSERT_GT(recovered_after, 0) << "never recovered";
  EXPECT_LE(recovered_after, 5);
}

TEST(SequentialLocalizer, AWindowOfScoresIsEnough) {
  SequentialLocalizer hmm;
  ASSERT_TRUE(hmm.ResetAt(20, 5).ok());
  const std::vector<int> window = {4, 5, 6};
  const std::vector<double> scores = {1, 3, 20};
  const SequentialUpdate u = hmm.Update(window, scores);
  EXPECT_EQ(u.best_segment, 6);
  double sum = 0;
  for (double p : hmm.belief()) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

TEST(SequentialLocalizer, FramesWithoutEvidenceKeepThePrediction) {
  SequentialLocalizer hmm;
  ASSERT_TRUE(hmm.ResetAt(10, 3).ok());
  const std::vector<double> zeros(10, 0.0);
  const SequentialUpdate u = hmm.Update(All(10), zeros);
  ASSERT_TRUE(u.status.ok());
  EXPECT_TRUE(u.best_segment == 3 || u.best_segment == 4);
  EXPECT_GT(u.entropy, 0.5);  // spread by the motion model
}

TEST(SequentialLocalizer, BadInputIsAnError) {
  SequentialLocalizer hmm;
  const std::vector<int> one = {0};
  const std::vector<double> score = {1};
  EXPECT_EQ(hmm.Update(one, score).status.code(), StatusCode::kFailedPrecondition);
  EXPECT_FALSE(hmm.Reset(0).ok());
  ASSERT_TRUE(hmm.Reset(5).ok());
  const std::vector<double> nan_score = {std::nan("")};
  EXPECT_NE(hmm.Update(one, nan_score).status.message().find("not finite"), std::string::npos);
  const std::vector<int> off = {7};
  EXPECT_FALSE(hmm.Update(off, score).status.ok());
  EXPECT_FALSE(hmm.ResetAt(5, 5).ok());
  SequentialOptions o;
  o.likelihood_floor = 0;
  EXPECT_NE(o.Check().message().find("likelihood_floor"), std::string::npos);
  o = {};
  o.stay = o.advance = o.skip = o.back = 0;
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace retrace

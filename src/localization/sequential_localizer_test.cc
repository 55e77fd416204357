#include "retrace/localization/sequential_localizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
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

int MostLikely(const SequentialLocalizer& hmm) {
  const std::vector<double>& b = hmm.belief();
  return static_cast<int>(std::max_element(b.begin(), b.end()) - b.begin());
}

TEST(SequentialLocalizer, TheTeachClockCarriesTheBeliefThroughFramesWithoutEvidence) {
  // Half a segment per frame, every score zero (the vehicle is lost): the
  // belief moves on at the pace alone.
  SequentialLocalizer hmm;
  ASSERT_TRUE(hmm.ResetAt(40, 2).ok());
  const std::vector<double> zeros(40, 0.0), half(40, 0.5);
  for (int frame = 0; frame < 12; ++frame) ASSERT_TRUE(hmm.Update(All(40), zeros, half).status.ok());
  EXPECT_NEAR(MostLikely(hmm), 8, 1) << "12 frames at half a segment each";
  // No time elapsed: no progress.
  ASSERT_TRUE(hmm.ResetAt(40, 2).ok());
  const std::vector<double> none(40, 0.0);
  for (int frame = 0; frame < 12; ++frame) hmm.Update(All(40), zeros, none);
  EXPECT_EQ(MostLikely(hmm), 2);
}

TEST(SequentialLocalizer, MorePhasesMakeTheTimeInASegmentRegular) {
  // Erlang durations: the same mean progress, less spread about it.
  const auto spread = [](int phases) {
    SequentialOptions options;
    options.phases = phases;
    options.uniform_mix = 0;
    SequentialLocalizer hmm(options);
    EXPECT_TRUE(hmm.ResetAt(60, 0).ok());
    const std::vector<double> zeros(60, 0.0), pace(60, 0.5);
    for (int frame = 0; frame < 40; ++frame) hmm.Update(All(60), zeros, pace);
    double mean = 0, variance = 0;
    for (int s = 0; s < 60; ++s) mean += s * hmm.belief()[s];
    for (int s = 0; s < 60; ++s) variance += (s - mean) * (s - mean) * hmm.belief()[s];
    // 40 frames of half a segment, less the 5 % that fall back one.
    EXPECT_NEAR(mean, 40 * (0.95 * 0.5 - 0.05), 1) << phases << " phases";
    return std::sqrt(variance);
  };
  const double one = spread(1), three = spread(3);
  EXPECT_LT(three, 0.7 * one) << "one phase " << one << ", three " << three;
}

TEST(SequentialLocalizer, AWindowSaysNothingAboutTheSegmentsBeyondIt) {
  // A segment per frame on flat, uninformative scores over a window around
  // the belief: floored, the segments beyond the window hold the belief
  // back; valued like the scored ones, it keeps the pace.
  const auto lag = [](UnscoredSegments unscored) {
    SequentialLocalizer hmm;
    EXPECT_TRUE(hmm.ResetAt(40, 0).ok());
    const std::vector<double> pace(40, 1.0), flat = {10, 10, 10};
    for (int frame = 1; frame <= 20; ++frame) {
      const int centre = MostLikely(hmm);
      const std::vector<int> window = {std::max(0, centre - 1), centre, centre + 1};
      hmm.Update(window, flat, pace, unscored);
    }
    return 20 - MostLikely(hmm);
  };
  EXPECT_LE(std::abs(lag(UnscoredSegments::kLikeTheScored)), 2);
  EXPECT_GE(lag(UnscoredSegments::kUnlikely), 5);
}

TEST(SequentialLocalizer, ALongGapIsCappedNotABlowUp) {
  SequentialLocalizer hmm;
  ASSERT_TRUE(hmm.ResetAt(10, 1).ok());
  const std::vector<double> zeros(10, 0.0), endless(10, std::numeric_limits<double>::infinity());
  const SequentialUpdate u = hmm.Update(All(10), zeros, endless);
  ASSERT_TRUE(u.status.ok());
  double sum = 0;
  for (double p : hmm.belief()) {
    EXPECT_TRUE(std::isfinite(p));
    sum += p;
  }
  EXPECT_NEAR(sum, 1, 1e-9);
  EXPECT_LE(MostLikely(hmm), 1 + 5) << "at most max_expected_moves (3) and its tail";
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
  o = {};
  o.phases = 0;
  EXPECT_NE(o.Check().message().find("phases"), std::string::npos);
  o = {};
  o.max_expected_moves = 0;
  EXPECT_NE(o.Check().message().find("max_expected_moves"), std::string::npos);
  const std::vector<double> too_few = {0.5, 0.5};
  const std::vector<double> scores5 = {1};
  EXPECT_NE(hmm.Update(one, scores5, too_few).status.message().find("expected moves"), std::string::npos);
}

}  // namespace
}  // namespace retrace

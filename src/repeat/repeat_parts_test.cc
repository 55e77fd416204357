// The repeat engine's parts on their own: exposure, psi_0 / Z_0, speed and
// reach detection, the heading guide.
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "src/testing/test_data.h"

#include "retrace/core/image.h"
#include "retrace/repeat/climb_on_the_spot.h"
#include "retrace/repeat/exposure_compensator.h"
#include "retrace/repeat/heading_guide.h"
#include "retrace/repeat/reach_detector.h"
#include "retrace/repeat/route_odometer.h"
#include "retrace/repeat/sensor_bias.h"
#include "retrace/repeat/sensor_targets.h"
#include "retrace/repeat/speed_policy.h"

namespace retrace {
namespace {

ExposureReference MeanOnly(double mean) { return {.mean_intensity = mean}; }

TEST(ExposureCompensator, ScalesAFrameTowardsItsKeyframeOnlyBeyondTheTolerance) {
  ExposureCompensator compensator;
  const cv::Mat frame(10, 10, CV_8U, cv::Scalar(100));
  double gain = 0;
  EXPECT_EQ(compensator.Apply(frame, MeanOnly(103), &gain).data, frame.data) << "within 5 %: untouched";
  EXPECT_EQ(gain, 1);
  const cv::Mat& brighter = compensator.Apply(frame, MeanOnly(150), &gain);
  EXPECT_DOUBLE_EQ(gain, 1.5);
  EXPECT_EQ(brighter.at<std::uint8_t>(0, 0), 150);
  compensator.Apply(cv::Mat(10, 10, CV_8U, cv::Scalar(20)), MeanOnly(250), &gain);
  EXPECT_DOUBLE_EQ(gain, 5) << "clamped to max_gain";
  compensator.Apply(frame, MeanOnly(0), &gain);
  EXPECT_EQ(gain, 1) << "an unknown reference leaves the frame alone";
  compensator.Apply(cv::Mat(10, 10, CV_8U, cv::Scalar(0)), MeanOnly(100), &gain);
  EXPECT_EQ(gain, 1) << "a black frame has nothing to scale";
  ExposureOptions off;
  off.enabled = false;
  ExposureCompensator disabled(off);
  disabled.Apply(frame, MeanOnly(150), &gain);
  EXPECT_EQ(gain, 1);
  ExposureOptions bad;
  bad.max_gain = 0.5;
  EXPECT_NE(bad.Check().message().find("max_gain"), std::string::npos);
  bad = {};
  bad.equalize_below = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(bad.Check().message().find("equalize_below"), std::string::npos);
  bad = {};
  bad.equalize_tiles = 0;
  EXPECT_NE(bad.Check().message().find("equalize_tiles"), std::string::npos);
}

// Dusk: the sky half keeps most of its light, the ground half a quarter.
// The ground's gain brings the ground back; the whole frame's would leave
// it half as bright. A route without the ground level falls back to the
// whole frame.
TEST(ExposureCompensator, MatchesTheGroundWhereTheRouteStoresIt) {
  cv::Mat dusk(10, 10, CV_8U, cv::Scalar(140));
  dusk.rowRange(5, 10).setTo(20);
  EXPECT_DOUBLE_EQ(GroundIntensity(dusk), 20);
  const ExposureReference taught{.mean_intensity = 140, .ground_intensity = 80};
  ExposureCompensator compensator;
  double gain = 0;
  const cv::Mat& ground = compensator.Apply(dusk, taught, &gain);
  EXPECT_DOUBLE_EQ(gain, 4);
  EXPECT_EQ(ground.at<std::uint8_t>(9, 0), 80);
  compensator.Apply(dusk, MeanOnly(140), &gain);
  EXPECT_DOUBLE_EQ(gain, 140.0 / 80) << "no ground level stored: the whole frame's mean";
  ExposureOptions whole;
  whole.region = ExposureRegion::kWholeFrame;
  ExposureCompensator(whole).Apply(dusk, taught, &gain);
  EXPECT_DOUBLE_EQ(gain, 140.0 / 80);
  // In the teach's light the whole frame matches, whatever the ground half
  // in front shows: no gain.
  const ExposureReference same_light{.mean_intensity = 80, .ground_intensity = 40};
  EXPECT_EQ(compensator.Apply(dusk, same_light, &gain).data, dusk.data);
  EXPECT_EQ(gain, 1);
}

TEST(ExposureCompensator, EqualizesOnlyAStarvedFrame) {
  ExposureCompensator compensator;
  const ExposureReference keyframe{.mean_intensity = 100, .features = 400};
  EXPECT_TRUE(compensator.Starved(279, keyframe));
  EXPECT_FALSE(compensator.Starved(280, keyframe)) << "0.7 x the keyframe's";
  EXPECT_FALSE(compensator.Starved(0, MeanOnly(100))) << "the keyframe's count unknown";
  ExposureOptions never;
  never.equalize_below = 0;
  EXPECT_FALSE(ExposureCompensator(never).Starved(0, keyframe));
  // Relocalizing after starved frames: starved whatever the count, unless
  // equalizing is off.
  ExposureReference after_starved = MeanOnly(100);
  after_starved.starved_light = true;
  EXPECT_TRUE(compensator.Starved(100000, after_starved));
  EXPECT_FALSE(ExposureCompensator(never).Starved(0, after_starved));
  // Dim, faint texture (grey levels 40 to 47) comes out with its contrast
  // stretched, by at most about the clip limit's slope.
  cv::Mat dim(320, 320, CV_8U);
  cv::RNG random(7);
  random.fill(dim, cv::RNG::UNIFORM, 40, 48);
  double low = 0, high = 0;
  cv::minMaxLoc(compensator.Equalize(dim), &low, &high);
  EXPECT_GT(high - low, 2 * 7.0);
  EXPECT_LT(high - low, 5 * 7.0);
}

TEST(SensorTargets, TheEndKeyframeWhereTheRouteTurnedTheMeanElsewhere) {
  // Segment 0 straight (1 degree in 2 s), segment 1 a turn on the spot
  // (40 degrees in 1 s).
  const std::vector<KeyframeMeta> meta = {{0, 350, 1.0, 0}, {2, 351, 1.4, 0}, {3, 31, 2.0, 0}};
  EXPECT_NEAR(TaughtTurnRate(meta, 0), 0.5, 1e-12);
  EXPECT_NEAR(TaughtTurnRate(meta, 1), 40, 1e-12);
  SensorTargetOptions options;
  EXPECT_FALSE(TaughtTurningOnTheSpot(meta, 0, options));
  EXPECT_TRUE(TaughtTurningOnTheSpot(meta, 1, options));
  options.turn_rate_dps = 40;
  EXPECT_FALSE(TaughtTurningOnTheSpot(meta, 1, options)) << "faster than the rate, not at it";
  options.turn_rate_dps = SensorTargetOptions{}.turn_rate_dps;
  const SensorTargets straight = SegmentSensorTargets(meta, 0, options);
  EXPECT_NEAR(straight.heading_deg, 350.5, 1e-9);
  EXPECT_NEAR(straight.altitude_m, 1.2, 1e-12);
  const SensorTargets turn = SegmentSensorTargets(meta, 1, options);
  EXPECT_DOUBLE_EQ(turn.heading_deg, 31);
  EXPECT_DOUBLE_EQ(turn.altitude_m, 2.0);
  options.target = SensorTarget::kSegmentMean;
  EXPECT_NEAR(SegmentSensorTargets(meta, 1, options).heading_deg, 11, 1e-9) << "the mean across north";
  options.target = SensorTarget::kEndKeyframe;
  EXPECT_DOUBLE_EQ(SegmentSensorTargets(meta, 0, options).heading_deg, 351);
  const std::vector<KeyframeMeta> stills = {{0, 0, 1, 0}, {0, 90, 1, 0}};
  EXPECT_EQ(TaughtTurnRate(stills, 0), 0) << "no timing: no turn rate";
  EXPECT_EQ(TaughtSegmentSeconds(meta), (std::vector<double>{2, 1}));
  EXPECT_NEAR(TaughtClimbRate(meta, 0), 0.2, 1e-12);
  EXPECT_NEAR(TaughtClimbRate(meta, 1), 0.6, 1e-12);
  EXPECT_EQ(TaughtClimbRate(stills, 0), 0) << "no timing: no climb rate";
  EXPECT_EQ(TaughtSegmentSeconds(stills), (std::vector<double>{0})) << "passed on as stored: the tracker decides";
}

TEST(SpeedPolicy, ThePaceIsCruiseOverTheTaughtSpeed) {
  SpeedPolicyOptions options;
  EXPECT_DOUBLE_EQ(SpeedPolicy(options).Pace(), 1) << "unknown taught speed: the teach pace";
  options.cruise_speed_mps = 1.5;
  options.taught_speed_mps = 1.0;
  EXPECT_DOUBLE_EQ(SpeedPolicy(options).Pace(), 1.5);
  options.taught_speed_mps = -1;
  EXPECT_NE(options.Check().message().find("taught_speed_mps"), std::string::npos);
}

TEST(SpeedPolicy, CruisesWhenConfidentAndSlowsForDoubtAndTurns) {
  const SpeedPolicy policy;  // cruise 0.6, min 0.1, confident at 40
  EXPECT_DOUBLE_EQ(policy.ForwardSpeed(40, 6, 0, 0), 0.6);
  EXPECT_DOUBLE_EQ(policy.ForwardSpeed(6, 6, 0, 0), 0.1);
  EXPECT_NEAR(policy.ForwardSpeed(23, 6, 0, 0), 0.35, 1e-12) << "half way";
  EXPECT_NEAR(policy.ForwardSpeed(40, 6, 20, 0), 0.3, 1e-12) << "a 20-degree correction halves it";
  EXPECT_NEAR(policy.ForwardSpeed(40, 6, -40, 0), 0, 1e-12) << "stops to turn beyond 30 degrees";
  EXPECT_NEAR(policy.ForwardSpeed(40, 6, 0, 15), 0.3, 1e-12) << "a route taught turning at 15 deg/s";
  EXPECT_NEAR(policy.ForwardSpeed(40, 6, 0, 100), 0.6 * 0.2, 1e-12) << "never below min_turn_speed_factor";
  EXPECT_DOUBLE_EQ(policy.ForwardSpeed(40, 6, 0, 0, 0.2), 0.6) << "a climb along a leg";
  EXPECT_NEAR(policy.ForwardSpeed(40, 6, 0, 0, 0.5), 0.6 * 0.2, 1e-12) << "a climb on the spot";
  EXPECT_NEAR(policy.ForwardSpeed(6, 6, 0, 0, 0.5), 0.1, 1e-12) << "never faster than the doubt allows";
  EXPECT_TRUE(policy.ClimbsInPlace(0.5));
  EXPECT_FALSE(policy.ClimbsInPlace(0.2));
  EXPECT_DOUBLE_EQ(policy.lost_speed(), 0.1);
  // Lost with the place known: half what the start keyframe's matches give,
  // slowed as ever for a correction, never below the lost speed.
  EXPECT_DOUBLE_EQ(policy.PlaceKnownSpeed(40, 6, 0, 0), 0.3);
  EXPECT_NEAR(policy.PlaceKnownSpeed(23, 6, 0, 0), 0.175, 1e-12);
  EXPECT_NEAR(policy.PlaceKnownSpeed(40, 6, 20, 0), 0.15, 1e-12);
  EXPECT_DOUBLE_EQ(policy.PlaceKnownSpeed(6, 6, 0, 0), 0.1);
  SpeedPolicyOptions too_fast;
  too_fast.place_known_speed_factor = 1.5;
  EXPECT_FALSE(too_fast.Check().ok());
  SpeedPolicyOptions off;
  off.turn_overdue_after = 0;
  EXPECT_DOUBLE_EQ(SpeedPolicy(off).TurnBudget(30, 1e9, 2), 1) << "no turn budget when off";
  EXPECT_FALSE(SpeedPolicy(off).TurnDone(30, 1e9, 2, 0)) << "no budget, no turn done";
  const SpeedPolicy& with_budget = policy;  // the default: 1.5 times the taught duration
  // A turn taught on the spot over 2 s is flown forward for 3 s at most.
  EXPECT_DOUBLE_EQ(with_budget.TurnBudget(30, 2.9, 2), 1);
  EXPECT_DOUBLE_EQ(with_budget.TurnBudget(30, 3.1, 2), 0) << "then it turns on the spot";
  EXPECT_DOUBLE_EQ(with_budget.TurnBudget(15, 30, 2), 1) << "a turn along a leg keeps its speed";
  EXPECT_DOUBLE_EQ(with_budget.TurnBudget(30, 30, 0), 1) << "a segment with no clock has no budget";
  EXPECT_DOUBLE_EQ(with_budget.TurnBudget(30, 30, std::nan("")), 1);
  // Overdue, the turn is done once the vehicle faces the keyframe's way.
  EXPECT_TRUE(with_budget.TurnDone(30, 3.1, 2, -4.9));
  EXPECT_FALSE(with_budget.TurnDone(30, 3.1, 2, 5.1)) << "still turning";
  EXPECT_FALSE(with_budget.TurnDone(30, 2.9, 2, 0)) << "within the budget it creeps on as taught";
  EXPECT_FALSE(with_budget.TurnDone(15, 30, 2, 0)) << "a turn along a leg ends by the view";
  EXPECT_FALSE(with_budget.TurnDone(30, 7.9, 2, 90)) << "turning on the spot for up to 5 s";
  EXPECT_TRUE(with_budget.TurnDone(30, 8.1, 2, 90)) << "then done, whatever the heading";
  SpeedPolicyOptions budgeted;
  budgeted.turn_overdue_after = -1;
  EXPECT_NE(budgeted.Check().message().find("turn_overdue_after"), std::string::npos);
  budgeted.turn_overdue_after = 1.5;
  budgeted.turn_done_deg = std::nan("");
  EXPECT_NE(budgeted.Check().message().find("turn_done_deg"), std::string::npos);
  budgeted.turn_done_deg = 5;
  budgeted.max_turn_hold_s = std::numeric_limits<double>::infinity();
  EXPECT_NE(budgeted.Check().message().find("max_turn_hold_s"), std::string::npos);
  SpeedPolicyOptions bad;
  bad.min_speed_mps = 1;
  EXPECT_NE(bad.Check().message().find("cruise_speed_mps"), std::string::npos);
}

TEST(ReachDetector, NeedsGrownFeaturesOnEnoughMatchesForSeveralFrames) {
  ReachDetector reach;  // 0.97, 2 frames, 15 matches
  EXPECT_FALSE(reach.Update(1.0, 20));
  EXPECT_TRUE(reach.Update(0.98, 20));
  EXPECT_FALSE(reach.Update(1.0, 20)) << "the count starts again after a reach";
  EXPECT_FALSE(reach.Update(1.0, 10)) << "too few matches to judge";
  EXPECT_FALSE(reach.Update(1.0, 20));
  EXPECT_FALSE(reach.Update(0.9, 20)) << "not grown enough: the run breaks";
  FeatureSet current, keyframe;
  current.keypoints.resize(2);
  keyframe.keypoints.resize(2);
  current.keypoints[0].size = 20;
  current.keypoints[1].size = 30;
  keyframe.keypoints[0].size = 20;
  keyframe.keypoints[1].size = 40;
  EXPECT_DOUBLE_EQ(MeanSizeRatio(current, keyframe, {{0, 0, 0}, {1, 1, 0}}), 0.875);
  EXPECT_EQ(MeanSizeRatio(current, keyframe, {}), 0);
  ReachOptions bad;
  bad.frames = 0;
  EXPECT_FALSE(bad.Check().ok());
}

// The route's last keyframe: reached where the matches have spread out to
// where the keyframe saw them, not on the size ratio alone
// (ReachOptions::final_expansion says why).
TEST(ReachDetector, TheFinalKeyframeIsReachedWhereTheMatchesHaveSpreadOut) {
  ReachDetector reach;  // 0.97, 2 frames, 15 matches; expansion -0.0008
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, -0.003));
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, -0.003)) << "grown, but still contracted: short of the end";
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, 0.0002));
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, -0.0012)) << "noise: the count starts again";
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, -0.0004)) << "within the margin: past its peak the expansion can fall";
  EXPECT_TRUE(reach.UpdateFinal(0.98, 50, 0.0004)) << "two frames at or past the keyframe";
  // The drawn route that went on 2.4 m past its end with a margin of
  // -0.0005: at the keyframe its expansion read -0.00072, then -0.00043.
  EXPECT_FALSE(reach.UpdateFinal(0.975, 167, -0.00072));
  EXPECT_TRUE(reach.UpdateFinal(0.975, 158, -0.00043)) << "both within the margin";
  // Never judged on too few matches, nor at the keyframe on ungrown features.
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(reach.UpdateFinal(0.9, 50, 0.0004));
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(reach.UpdateFinal(0.98, 5, 0.01));
  // Past it, whatever the size ratio: haze's last frames, 0.94 and spread out.
  EXPECT_FALSE(reach.UpdateFinal(0.944, 61, 0.00076));
  EXPECT_TRUE(reach.UpdateFinal(0.952, 48, 0.00111));
  ReachOptions bad;
  bad.final_expansion = NAN;
  EXPECT_FALSE(bad.Check().ok());
  bad = {};
  bad.final_past_expansion = -0.001;
  EXPECT_NE(bad.Check().message().find("final_past_expansion"), std::string::npos);
}

TEST(ReachDetector, BeforeATurnOnTheSpotEitherTheSizesOrTheSpreadSayReached) {
  ReachDetector reach;  // 0.97, 2 frames, 15 matches; before a turn, expansion -0.0002, size gate -0.002
  EXPECT_FALSE(reach.UpdateBeforeTurn(0.95, 50, 0.0004));
  EXPECT_TRUE(reach.UpdateBeforeTurn(0.95, 50, 0.0003)) << "spread out past the keyframe, the sizes short of it";
  EXPECT_FALSE(reach.UpdateBeforeTurn(0.98, 50, -0.0015));
  EXPECT_TRUE(reach.UpdateBeforeTurn(0.98, 50, -0.0015)) << "grown, and near: the size ratio's rule";
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(reach.UpdateBeforeTurn(0.95, 50, -0.003)) << "neither";
  for (int i = 0; i < 4; ++i) {
    EXPECT_FALSE(reach.UpdateBeforeTurn(0.98, 50, -0.003)) << "grown, but the near features still far in";
  }
  ReachOptions ungated;
  ungated.before_turn_size_gate = -1;
  ReachDetector sizes_alone(ungated);
  EXPECT_FALSE(sizes_alone.UpdateBeforeTurn(0.98, 50, -0.003));
  EXPECT_TRUE(sizes_alone.UpdateBeforeTurn(0.98, 50, -0.003)) << "without the gate the sizes say it alone";
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(reach.UpdateBeforeTurn(0.95, 50, -0.003));
  EXPECT_FALSE(reach.UpdateBeforeTurn(0.98, 50, -0.003, /*taught_forward=*/false));
  EXPECT_TRUE(reach.UpdateBeforeTurn(0.98, 50, -0.003, /*taught_forward=*/false))
      << "a segment taught climbing on the spot: its expansion says nothing, the sizes say it alone";
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(reach.UpdateBeforeTurn(0.98, 5, 0.01)) << "too few matches";
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(reach.UpdateBeforeTurn(0.95, 50, -0.0004)) << "its margin, not the end's";
  ReachOptions bad;
  bad.before_turn_expansion = INFINITY;
  EXPECT_NE(bad.Check().message().find("before_turn_expansion"), std::string::npos);
  ReachOptions bad_gate;
  bad_gate.before_turn_size_gate = NAN;
  EXPECT_NE(bad_gate.Check().message().find("before_turn_size_gate"), std::string::npos);
}

// Keyframes of `count` random features over a 640x480 image, and a second
// view of the same features moved by `move(x, y)`.
struct TwoViews {
  FeatureSet first, second;
};
template <typename Move>
TwoViews ViewsOf(int count, Move move) {
  TwoViews views;
  std::uint32_t state = 12345;
  auto next = [&state] { return state = state * 1664525u + 1013904223u; };
  for (FeatureSet* set : {&views.first, &views.second}) {
    set->image_width = 640;
    set->image_height = 480;
  }
  for (int i = 0; i < count; ++i) {
    Keypoint k;
    k.x = static_cast<float>(20 + next() % 600);
    k.y = static_cast<float>(20 + next() % 440);
    k.size = 15;
    Descriptor d;
    for (auto& byte : d) byte = static_cast<std::uint8_t>(next() >> 24);
    views.first.keypoints.push_back(k);
    views.first.descriptors.push_back(d);
    const cv::Point2f moved = move(k.x, k.y);
    k.x = moved.x;
    k.y = moved.y;
    views.second.keypoints.push_back(k);
    views.second.descriptors.push_back(d);
  }
  return views;
}

std::vector<FilteredMatch> OneToOne(int count) {
  std::vector<FilteredMatch> matches;
  for (int i = 0; i < count; ++i) matches.push_back({i, i, 0});
  return matches;
}

TEST(ClimbOnTheSpot, HorizontalParallaxIgnoresWhatMovesTheWholeView) {
  const auto climbed = ViewsOf(100, [](float x, float y) { return cv::Point2f(x + 7, y - 25); });
  EXPECT_NEAR(HorizontalParallax(climbed.second, climbed.first, OneToOne(100)), 0, 1e-9)
      << "a yaw and a climb shift every feature alike";
  // Forward: features spread from the centre by 5 % of their offset.
  const auto forward = ViewsOf(100, [](float x, float y) { return cv::Point2f(320 + 1.05f * (x - 320), y); });
  const double spread = HorizontalParallax(forward.second, forward.first, OneToOne(100));
  EXPECT_GT(spread, 0.005) << "about 0.05 x 150 px / 640";
  EXPECT_LT(spread, 0.02);
  EXPECT_EQ(HorizontalParallax(forward.second, forward.first, {}), 0);
}

// Keyframes 0 -> 1 taught climbing on the spot, 1 -> 2 flown forward.
KeyframeSet ClimbThenForward() {
  const auto climbed = ViewsOf(120, [](float x, float y) { return cv::Point2f(x + 0.2f, y + 30); });
  KeyframeSet keyframes;
  EXPECT_TRUE(keyframes.Add(climbed.first).ok());
  EXPECT_TRUE(keyframes.Add(climbed.second).ok());
  // Keyframe 2 is keyframe 1's features moved forward.
  FeatureSet ahead = climbed.second;
  for (std::size_t i = 0; i < ahead.keypoints.size(); ++i) {
    ahead.keypoints[i].x = 320 + 1.03f * (ahead.keypoints[i].x - 320);
  }
  EXPECT_TRUE(keyframes.Add(ahead).ok());
  return keyframes;
}

TEST(ClimbOnTheSpot, TellsAClimbOnTheSpotFromOneFlownForward) {
  const KeyframeSet keyframes = ClimbThenForward();
  ClimbOnTheSpotOptions options;  // on by default, at 0.1 m
  ClimbOnTheSpot climbs(options, MatchFilterOptions{}, keyframes.segment_count());
  EXPECT_TRUE(climbs.TaughtStill(keyframes, 0));
  EXPECT_FALSE(climbs.TaughtStill(keyframes, 1)) << "spread 3 % from the centre: 4.5 px on average";
  EXPECT_FALSE(climbs.TaughtStill(keyframes, 2)) << "no such segment";
  EXPECT_FALSE(climbs.TaughtStill(keyframes, -1));
  options.min_matches = 500;
  EXPECT_FALSE(ClimbOnTheSpot(options, MatchFilterOptions{}, 2).TaughtStill(keyframes, 0)) << "too few matches";
  options = {};
  options.height_within_m = 0;
  EXPECT_FALSE(ClimbOnTheSpot(options, MatchFilterOptions{}, 2).TaughtStill(keyframes, 0)) << "off";
}

TEST(ClimbOnTheSpot, IsDoneAtTheKeyframesHeightOrWhenHeldTooLong) {
  ClimbOnTheSpotOptions options;
  EXPECT_EQ(options.height_within_m, 0.1) << "the default";
  const ClimbOnTheSpot climbs(options, MatchFilterOptions{}, 1);
  EXPECT_FALSE(climbs.HeightReached(2.85, 2, 3));
  EXPECT_TRUE(climbs.HeightReached(2.9, 2, 3));
  EXPECT_TRUE(climbs.HeightReached(3.4, 2, 3)) << "past it";
  EXPECT_FALSE(climbs.HeightReached(3.15, 4, 3)) << "a descent";
  EXPECT_TRUE(climbs.HeightReached(3.1, 4, 3));
  EXPECT_FALSE(climbs.HeightReached(NAN, 2, 3));
  EXPECT_FALSE(climbs.HeightReached(3, 3, 3)) << "no climb";
  EXPECT_FALSE(climbs.HoldOver(4.9, 1));
  EXPECT_TRUE(climbs.HoldOver(5.1, 1)) << "taught 1 s, held 4 s more";
  EXPECT_TRUE(climbs.HoldOver(4.1, NAN)) << "no taught time: the hold alone";
  options.height_within_m = 0;
  const ClimbOnTheSpot off(options, MatchFilterOptions{}, 1);
  EXPECT_FALSE(off.HeightReached(3, 2, 3));
  EXPECT_FALSE(off.HoldOver(100, 1));
  for (double bad : {-1.0, std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN()}) {
    ClimbOnTheSpotOptions o;
    o.height_within_m = bad;
    EXPECT_NE(o.Check().message().find("height_within_m"), std::string::npos) << bad;
    o = {};
    o.max_hold_s = bad;
    EXPECT_NE(o.Check().message().find("max_hold_s"), std::string::npos) << bad;
  }
  ClimbOnTheSpotOptions o;
  o.max_parallax = 0;
  EXPECT_FALSE(o.Check().ok());
  o = {};
  o.min_matches = 3;
  EXPECT_FALSE(o.Check().ok());
}

// Segments of 2, 3 and 5 taught seconds: keyframes 0-3, 10 s to the end.
TEST(RouteOdometer, CountsTheFlightSinceTheLastPlaceFixedAgainstWhatIsLeft) {
  RouteOdometer odometer({2, 3, 5});
  EXPECT_EQ(odometer.reading().fix_keyframe, -1) << "nothing fixed before tracking";
  odometer.Fly(1);
  odometer.FixAt(0);
  EXPECT_EQ(odometer.reading().flown_s, 0) << "what was flown before the fix does not count";
  EXPECT_EQ(odometer.reading().taught_to_end_s, 10);
  odometer.Fly(1.5);
  odometer.Fly(-1);
  odometer.Fly(NAN);
  odometer.Fly(INFINITY);
  EXPECT_EQ(odometer.reading().flown_s, 1.5) << "no negative or unknown flight";
  odometer.FixAt(2);  // the end of a turn on the spot
  EXPECT_EQ(odometer.reading().fix_keyframe, 2);
  EXPECT_EQ(odometer.reading().flown_s, 0);
  EXPECT_EQ(odometer.reading().taught_to_end_s, 5);
  odometer.Fly(0.5);
  odometer.FixAt(1);  // a tracker stepping back into a turn left behind
  odometer.FixAt(2);
  EXPECT_EQ(odometer.reading().fix_keyframe, 2);
  EXPECT_EQ(odometer.reading().flown_s, 0.5) << "a step back or the same fix again starts nothing";
  odometer.FixAt(4);
  odometer.FixAt(-1);
  EXPECT_EQ(odometer.reading().fix_keyframe, 2) << "keyframes off the route are not places";
  odometer.FixAt(3);
  EXPECT_EQ(odometer.reading().taught_to_end_s, 0);
  odometer.Reset();
  EXPECT_EQ(odometer.reading().fix_keyframe, -1);
  EXPECT_EQ(odometer.reading().flown_s, 0);
  // A crafted route's clock: a segment without a positive taught time adds none.
  RouteOdometer crafted({2, -4, NAN, 1});
  crafted.FixAt(0);
  EXPECT_EQ(crafted.reading().taught_to_end_s, 3);
}

TEST(ReachDetector, TheFinalKeyframeWaitsForTheVehicleToHaveFlownFarEnough) {
  ReachOptions options;
  options.final_after_flown = 0.9;
  ReachDetector reach(options);
  const RouteOdometerReading short_of_it{3, 8.9, 10}, far_enough{3, 9.0, 10}, unfixed{};
  EXPECT_FALSE(reach.FlownFarEnough(short_of_it));
  EXPECT_TRUE(reach.FlownFarEnough(far_enough));
  EXPECT_TRUE(reach.FlownFarEnough(unfixed)) << "no place fixed: the views alone judge";
  // Views that say "reached" on every frame, 0.1 s short of the bound.
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(reach.UpdateFinal(0.98, 50, 0, short_of_it)) << i;
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, 0, far_enough)) << "a frame short of it counted towards the two";
  EXPECT_TRUE(reach.UpdateFinal(0.98, 50, 0, far_enough));
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, -0.003, far_enough)) << "far enough, yet the views must still say so";
  EXPECT_FALSE(reach.UpdateFinal(0.98, 50, -0.003, far_enough));
  ReachOptions off;
  off.final_after_flown = 0;
  EXPECT_TRUE(ReachDetector(off).FlownFarEnough(short_of_it));
  for (double bad : {-0.1, 2.5, double{NAN}, double{INFINITY}}) {
    ReachOptions wrong;
    wrong.final_after_flown = bad;
    EXPECT_NE(wrong.Check().message().find("final_after_flown"), std::string::npos) << bad;
  }
}

TEST(ReachDetector, AnApproachToATurnIsOverdueTwiceItsTaughtTimeOn) {
  ReachDetector reach;  // approach_overdue_after 2
  EXPECT_FALSE(reach.ApproachOverdue(2.9, 1.5));
  EXPECT_TRUE(reach.ApproachOverdue(3.1, 1.5));
  EXPECT_FALSE(reach.ApproachOverdue(100, 0)) << "a segment with no taught time has no bound";
  EXPECT_FALSE(reach.ApproachOverdue(100, NAN));
  ReachOptions off;
  off.approach_overdue_after = 0;
  EXPECT_FALSE(ReachDetector(off).ApproachOverdue(100, 1.5));
  for (double bad : {-1.0, double{NAN}, double{INFINITY}}) {
    ReachOptions options;
    options.approach_overdue_after = bad;
    EXPECT_NE(options.Check().message().find("approach_overdue_after"), std::string::npos) << bad;
  }
}

// Points spread over a 640x360 view, as the keyframe saw them, and the
// same points seen from `scale` (< 1: before the keyframe, the view
// contracted towards the centre) with every point shifted `shift_x` and
// the near half (odd points) `aside_x` more (a sideways offset's parallax).
double Expansion(double scale, double shift_x, double aside_x) {
  FeatureSet current, keyframe;
  current.image_width = keyframe.image_width = 640;
  current.image_height = keyframe.image_height = 360;
  std::vector<FilteredMatch> matches;
  for (int i = 0; i < 40; ++i) {
    Keypoint k;
    k.x = static_cast<float>(20 + (i * 97) % 600);
    k.y = static_cast<float>(20 + (i * 53) % 320);
    keyframe.keypoints.push_back(k);
    k.x = static_cast<float>(320 + scale * (k.x - 320) + shift_x + (i % 2 ? aside_x : 0));
    k.y = static_cast<float>(180 + scale * (k.y - 180));
    current.keypoints.push_back(k);
    matches.push_back({i, i, 0});
  }
  return SignedExpansion(current, keyframe, matches);
}

TEST(ReachDetector, TheExpansionChangesSignAtTheKeyframeWhateverTheHeadingOrOffset) {
  EXPECT_LT(Expansion(0.95, 0, 0), -0.005) << "before the keyframe";
  EXPECT_NEAR(Expansion(1.0, 0, 0), 0, 1e-9) << "at it";
  EXPECT_GT(Expansion(1.05, 0, 0), 0.005) << "past it";
  EXPECT_NEAR(Expansion(1.0, 25, 0), 0, 1e-9) << "a heading error shifts all alike";
  EXPECT_NEAR(Expansion(1.0, 0, 6), 0, 0.0015) << "a sideways offset shifts near points one way";
  EXPECT_LT(Expansion(0.95, 25, 6), -0.004);
  EXPECT_EQ(SignedExpansion(FeatureSet{}, FeatureSet{}, {}), 0);
}

// Cues of views of one textured world: `dx` moves the scene right in the view.
class HeadingGuideTest : public ::testing::Test {
 protected:
  void SetUp() override {
    world_ = testing::BlurredNoise(1400, 700, 21, 5.0);
    ImageCue cue;
    ASSERT_TRUE(MakeImageCue(View(0), ImageShiftOptions{}, &cue).ok());
    ASSERT_TRUE(EncodeImageCue(cue, ImageShiftOptions{}, &stored_).ok());
    cues_ = RouteHeadingCues([this](int k, std::vector<std::uint8_t>* bytes) {
      if (k != 0) return Status::NotFound("keyframe " + std::to_string(k) + " has no heading cue");
      *bytes = stored_;
      return Status::Ok();
    });
  }
  cv::Mat View(int dx) const { return world_(cv::Rect(380 - dx, 170, 640, 360)).clone(); }
  cv::Mat world_;
  std::vector<std::uint8_t> stored_;
  RouteHeadingCues cues_;
};

TEST_F(HeadingGuideTest, ReadsTheTurnThatAlignsTheViewWithTheKeyframe) {
  HeadingGuide guide;
  const double deg_per_px = 0.1;
  for (const int dx : {-100, -30, 0, 60, 150}) {
    const cv::Mat frame = View(dx);
    guide.SetFrame(frame);
    const HeadingCueReading reading = guide.Read(cues_, 0, deg_per_px);
    ASSERT_TRUE(reading.status.ok()) << reading.status.ToString();
    EXPECT_TRUE(reading.confident) << "dx " << dx << " score " << reading.score;
    // The scene sits right of the keyframe's view: the camera is turned left of it, turn right.
    EXPECT_NEAR(reading.correction_deg, dx * deg_per_px, 0.85) << "dx " << dx;
  }
}

TEST_F(HeadingGuideTest, SaysWhyItHasNoReading) {
  HeadingGuide guide;
  const cv::Mat other = testing::BlurredNoise(640, 360, 77, 5.0);
  guide.SetFrame(other);
  HeadingCueReading reading = guide.Read(cues_, 0, 0.1);
  EXPECT_TRUE(reading.status.ok());
  EXPECT_FALSE(reading.confident) << "another place: score " << reading.score;
  EXPECT_LT(reading.score, HeadingGuideOptions{}.min_score);
  reading = guide.Read(cues_, 3, 0.1);
  EXPECT_EQ(reading.status.code(), StatusCode::kNotFound);
  EXPECT_NE(reading.status.message().find("keyframe 3"), std::string::npos) << reading.status.message();
  EXPECT_FALSE(guide.Read(RouteHeadingCues{}, 0, 0.1).status.ok()) << "a route without cues";
  const cv::Mat small(20, 20, CV_8U, cv::Scalar(9));
  guide.SetFrame(small);
  EXPECT_EQ(guide.Read(cues_, 0, 0.1).status.code(), StatusCode::kInvalidArgument) << "a frame of another size";
  HeadingGuideOptions off;
  off.enabled = false;
  HeadingGuide disabled(off);
  disabled.SetFrame(other);
  EXPECT_FALSE(disabled.Read(cues_, 0, 0.1).status.ok());
}

TEST(HeadingGuideOptions, CheckNamesTheField) {
  HeadingGuideOptions options;
  EXPECT_TRUE(options.Check().ok());
  options.min_score = std::nan("");
  EXPECT_NE(options.Check().message().find("min_score"), std::string::npos);
  options = {};
  options.max_disagreement_deg = 270;
  EXPECT_NE(options.Check().message().find("max_disagreement_deg"), std::string::npos);
  options = {};
  options.cue.ncc_weight = 1;
  EXPECT_NE(options.Check().message().find("ncc_weight"), std::string::npos);
}

}  // namespace
}  // namespace retrace

namespace retrace {
namespace {

TEST(SensorBias, LearnsTheCompassAndAltimeterOffsetsWhereTheFunnelLaneIsSure) {
  SensorBiasOptions both;
  both.enabled = true;
  both.learn_height = true;
  SensorBiasEstimator bias(both);
  const SensorTargets taught{350, 3.0};
  // Today's compass reads 15 degrees more and the altimeter 0.4 m more than
  // at teach: where the images say the vehicle is on the taught heading and
  // height, the sensors read 5 degrees and 3.4 m.
  for (int i = 0; i < 2000; ++i) bias.Update(5, 3.4, taught, 80, 0);
  EXPECT_NEAR(bias.heading_offset_deg(), 15, 0.1) << "across north";
  EXPECT_NEAR(bias.height_offset_m(), 0.4, 0.01);
  const SensorTargets now = bias.Correct(taught);
  EXPECT_NEAR(now.heading_deg, 5, 0.1);
  EXPECT_NEAR(now.altitude_m, 3.4, 0.01);
  SensorBiasOptions compass;
  compass.enabled = true;
  SensorBiasEstimator compass_only(compass);
  for (int i = 0; i < 2000; ++i) compass_only.Update(5, 3.4, taught, 80, 0);
  EXPECT_NEAR(compass_only.heading_offset_deg(), 15, 0.1);
  EXPECT_EQ(compass_only.height_offset_m(), 0) << "the altimeter's is learnt only when asked";
  SensorBiasEstimator unsure(both);
  for (int i = 0; i < 2000; ++i) unsure.Update(5, 3.4, taught, 10, 0);   // few matches
  for (int i = 0; i < 2000; ++i) unsure.Update(5, 3.4, taught, 80, 30);  // a turn taught on the spot
  for (int i = 0; i < 2000; ++i) unsure.Update(170, 9, taught, 80, 0);   // a wrong segment, not a sensor
  EXPECT_EQ(unsure.heading_offset_deg(), 0);
  EXPECT_EQ(unsure.height_offset_m(), 0);
  SensorBiasEstimator off;
  for (int i = 0; i < 100; ++i) off.Update(5, 3.4, taught, 80, 0);
  EXPECT_EQ(off.Correct(taught).heading_deg, 350) << "off by default: psi_0 as taught";
  SensorBiasOptions bad;
  bad.rate = 0;
  EXPECT_FALSE(bad.Check().ok());
}

}  // namespace
}  // namespace retrace

// The repeat engine's parts on their own: exposure, psi_0 / Z_0, speed and
// reach detection.
#include <cmath>

#include <gtest/gtest.h>

#include "retrace/repeat/exposure_compensator.h"
#include "retrace/repeat/reach_detector.h"
#include "retrace/repeat/sensor_targets.h"
#include "retrace/repeat/speed_policy.h"

namespace retrace {
namespace {

TEST(ExposureCompensator, ScalesAFrameTowardsItsKeyframeOnlyBeyondTheTolerance) {
  ExposureCompensator compensator;
  const cv::Mat frame(10, 10, CV_8U, cv::Scalar(100));
  double gain = 0;
  EXPECT_EQ(compensator.Apply(frame, 103, &gain).data, frame.data) << "within 5 %: untouched";
  EXPECT_EQ(gain, 1);
  const cv::Mat& brighter = compensator.Apply(frame, 150, &gain);
  EXPECT_DOUBLE_EQ(gain, 1.5);
  EXPECT_EQ(brighter.at<std::uint8_t>(0, 0), 150);
  compensator.Apply(frame, 250, &gain);
  EXPECT_DOUBLE_EQ(gain, 2) << "clamped to max_gain";
  compensator.Apply(frame, 0, &gain);
  EXPECT_EQ(gain, 1) << "an unknown reference leaves the frame alone";
  compensator.Apply(cv::Mat(10, 10, CV_8U, cv::Scalar(0)), 100, &gain);
  EXPECT_EQ(gain, 1) << "a black frame has nothing to scale";
  ExposureOptions off;
  off.enabled = false;
  ExposureCompensator disabled(off);
  disabled.Apply(frame, 150, &gain);
  EXPECT_EQ(gain, 1);
  ExposureOptions bad;
  bad.max_gain = 0.5;
  EXPECT_NE(bad.Check().message().find("max_gain"), std::string::npos);
}

TEST(SensorTargets, TheEndKeyframeWhereTheRouteTurnedTheMeanElsewhere) {
  // Segment 0 straight (1 degree in 2 s), segment 1 a turn on the spot
  // (40 degrees in 1 s).
  const std::vector<KeyframeMeta> meta = {{0, 350, 1.0, 0}, {2, 351, 1.4, 0}, {3, 31, 2.0, 0}};
  EXPECT_NEAR(TaughtTurnRate(meta, 0), 0.5, 1e-12);
  EXPECT_NEAR(TaughtTurnRate(meta, 1), 40, 1e-12);
  SensorTargetOptions options;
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
  EXPECT_DOUBLE_EQ(policy.lost_speed(), 0.1);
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

}  // namespace
}  // namespace retrace

#include "retrace/sim/simulation.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "retrace/control/lateral_offset.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/match_filter.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace::sim {
namespace {

TEST(SimWorld, IsTheSameForTheSameSeedAndKeepsTheRouteClear) {
  const World a, b;
  WorldOptions other_options;
  other_options.seed = 8;
  const World other(other_options);
  EXPECT_DOUBLE_EQ(a.TerrainHeight(123, -45), b.TerrainHeight(123, -45));
  EXPECT_NE(a.TerrainHeight(123, -45), other.TerrainHeight(123, -45));
  ASSERT_GE(a.route().size(), 2u);
  EXPECT_GT(a.TerrainHeight(250, 250), a.TerrainHeight(0, 0) + 10) << "mountains around the valley";
  for (const Tree& t : a.trees()) {
    for (const Vec3& w : a.route()) EXPECT_GT(std::hypot(t.base.x - w.x, t.base.y - w.y), 5.0);
  }
  WorldOptions bad;
  bad.route = {{500, 0, 2}, {0, 0, 2}};
  EXPECT_NE(bad.Check().message().find("inside the valley"), std::string::npos);
}

TEST(SimQuadrotor, FollowsVelocityCommandsWithALag) {
  const World world;
  Quadrotor q(&world);
  QuadrotorState start;
  start.position = {0, 0, 5};
  start.heading_deg = 90;  // east
  q.Reset(start);
  VelocityCommand c;
  c.forward_mps = 1;
  q.Step(c, 0.05);
  EXPECT_GT(q.state().forward_mps, 0);
  EXPECT_LT(q.state().forward_mps, 0.2) << "first-order lag";
  for (int i = 0; i < 200; ++i) q.Step(c, 0.05);
  EXPECT_NEAR(q.state().forward_mps, 1, 1e-3);
  EXPECT_GT(q.state().position.x, 8);
  EXPECT_NEAR(q.state().position.y, 0, 1e-6);
  c = {};
  c.yaw_rate_dps = 500;  // clamped to the limit
  for (int i = 0; i < 20; ++i) q.Step(c, 0.05);
  EXPECT_LE(q.state().yaw_rate_dps, QuadrotorOptions{}.max_yaw_rate_dps + 1e-9);
  q.Kick(90);
  c = {};
  c.vertical_mps = -5;
  for (int i = 0; i < 400; ++i) q.Step(c, 0.05);
  EXPECT_GE(q.state().position.z, world.TerrainHeight(q.state().position.x, q.state().position.y));
}

// The ground velocity sensor reads the wind's share too (it is what moves
// the vehicle over the ground), in the body's frame, off by its scale.
TEST(SimSensors, TheGroundVelocityIsTheMotionOverTheGroundInTheBodysFrame) {
  const World world;
  QuadrotorOptions windy;
  windy.wind = {0, 0.5, 0};  // from the south: a tailwind heading north
  Quadrotor q(&world, windy);
  QuadrotorState start;
  start.position = {0, 0, 5};
  q.Reset(start);  // heading north
  VelocityCommand c;
  c.forward_mps = 1;
  for (int i = 0; i < 200; ++i) q.Step(c, 0.05);
  EXPECT_NEAR(q.state().ground_velocity.y, 1.5, 1e-3);
  const double scale = SensorOptions{}.ground_speed_scale;
  auto mean_reading = [&](Sensors* sensors, const QuadrotorState& state, double* forward, double* lateral) {
    *forward = *lateral = 0;
    for (int i = 0; i < 400; ++i) {
      double f = 0, l = 0;
      sensors->ReadGroundVelocity(state, &f, &l);
      *forward += f / 400;
      *lateral += l / 400;
    }
  };
  Sensors sensors;
  double forward = 0, lateral = 0;
  mean_reading(&sensors, q.state(), &forward, &lateral);
  EXPECT_NEAR(forward, 1.5 * scale, 0.02);
  EXPECT_NEAR(lateral, 0, 0.02);
  QuadrotorState facing_east = q.state();
  facing_east.heading_deg = 90;
  mean_reading(&sensors, facing_east, &forward, &lateral);
  EXPECT_NEAR(forward, 0, 0.02) << "a motion across the heading is not along it";
  EXPECT_NEAR(lateral, -1.5 * scale, 0.02) << "facing east, a motion north is to the left";
  SensorOptions none;
  none.ground_speed = false;
  Sensors(none).ReadGroundVelocity(q.state(), &forward, &lateral);
  EXPECT_TRUE(std::isnan(forward) && std::isnan(lateral));
  // The other readings are drawn as they were without the sensor.
  Sensors with, without(none);
  double h1 = 0, a1 = 0, h2 = 0, a2 = 0;
  with.ReadGroundVelocity(q.state(), &forward, &lateral);
  with.Read(q.state(), 0.05, &h1, &a1);
  without.Read(q.state(), 0.05, &h2, &a2);
  EXPECT_EQ(h1, h2);
  EXPECT_EQ(a1, a2);
}

TEST(SimOptions, RefuseAGroundVelocitySensorOrLoopThatCannotBe) {
  ASSERT_TRUE(SimOptions{}.Check().ok());
  for (double noise : {-0.1, 11.0, std::nan("")}) {
    SimOptions bad;
    bad.sensors.ground_speed_noise_mps = noise;
    EXPECT_NE(bad.Check().message().find("ground speed noise"), std::string::npos) << noise;
  }
  for (double scale : {0.0, -1.0, 11.0, std::nan("")}) {
    SimOptions bad;
    bad.sensors.ground_speed_scale = scale;
    EXPECT_FALSE(bad.Check().ok()) << scale;
  }
  SimOptions bad;
  bad.navigator.ground_velocity.proportional = -1;
  EXPECT_NE(bad.Check().message().find("ground velocity loop"), std::string::npos);
}

TEST(SimSensors, AreNoisyAroundTheTruth) {
  Sensors sensors;
  QuadrotorState s;
  s.heading_deg = 10;
  s.position.z = 3;
  double heading_sum = 0, altitude_sum = 0;
  for (int i = 0; i < 400; ++i) {
    double h = 0, a = 0;
    sensors.Read(s, 0.05, &h, &a);
    heading_sum += AngleDifferenceDegrees(h, 10);
    altitude_sum += a - 3;
  }
  EXPECT_LT(std::abs(heading_sum / 400), 3.0);
  EXPECT_LT(std::abs(altitude_sum / 400), 0.02);
}

class SimRendering : public ::testing::Test {
 protected:
  void SetUp() override {
    CameraOptions camera;
    camera.noise_sigma = 0;
    const Status status = renderer_.Init(world_, camera);
    if (status.code() == StatusCode::kFailedPrecondition) GTEST_SKIP() << status.message();
    ASSERT_TRUE(status.ok()) << status.ToString();
  }
  World world_;
  Renderer renderer_;
};

TEST_F(SimRendering, DrawsATexturedWorldTheFeatureEngineCanUse) {
  cv::Mat a, b, colour;
  const CameraPose pose{world_.route().front(), 20};
  ASSERT_TRUE(renderer_.Render(pose, &a, &colour).ok());
  ASSERT_TRUE(renderer_.Render(pose, &b).ok());
  EXPECT_EQ(a.size(), cv::Size(640, 360));
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0) << "same pose, same frame";
  cv::Scalar mean, sigma;
  cv::meanStdDev(a, mean, sigma);
  EXPECT_GT(sigma[0], 15) << "a textured scene, not a flat colour";
  FeatureExtractor extractor;
  FeatureSet features;
  ASSERT_TRUE(extractor.Extract(a, &features).status.ok());
  EXPECT_GT(features.size(), 200u);
  int large = 0;
  for (const Keypoint& k : features.keypoints) large += k.size > 30 ? 1 : 0;
  EXPECT_GT(large, 10) << "features at several scales";
  // Turning changes the view.
  ASSERT_TRUE(renderer_.Render({pose.position, 110}, &b).ok());
  EXPECT_GT(cv::norm(a, b, cv::NORM_L1) / static_cast<double>(a.total()), 10.0);
}

// The epipole (control/lateral_offset.h, LateralCue::kEpipole) on rendered
// views, matched as a repeat matches them (Algorithm 2's distance and size
// stages): at the middle of every leg of the demo route, a keyframe 2 m
// ahead and the camera 0.5 m to one side, turned 3 degrees. The truth is
// d / a = +-0.25.
TEST_F(SimRendering, TheEpipoleOfRenderedViewsSaysWhichSideOfThePathTheCameraIs) {
  FeatureExtractor extractor;
  LateralOffsetOptions options;
  options.enabled = true;
  options.cue = LateralCue::kEpipole;
  const double focal_px = 0.5 * std::hypot(640.0, 360.0) / std::tan(CameraOptions{}.diagonal_fov_deg * M_PI / 360);
  const std::vector<Vec3>& route = world_.route();
  int cases = 0, read = 0, right_side = 0;
  std::vector<double> errors;
  cv::Mat grey;
  FeatureSet keyframe, current;
  for (std::size_t i = 1; i < route.size(); ++i) {
    const double dx = route[i].x - route[i - 1].x, dy = route[i].y - route[i - 1].y, leg = std::hypot(dx, dy);
    if (leg < 4) continue;
    const double heading = std::atan2(dx, dy) * 180 / M_PI, h = heading * M_PI / 180;
    const Vec3 middle{route[i - 1].x + dx / 2, route[i - 1].y + dy / 2, (route[i - 1].z + route[i].z) / 2};
    ASSERT_TRUE(renderer_.Render({{middle.x + 2 * dx / leg, middle.y + 2 * dy / leg, middle.z}, heading}, &grey).ok());
    ASSERT_TRUE(extractor.Extract(grey, &keyframe).status.ok());
    const HammingMatcher matcher(keyframe.descriptors);
    for (double side : {-0.5, 0.5}) {
      const Vec3 beside{middle.x + side * std::cos(h), middle.y - side * std::sin(h), middle.z};
      ASSERT_TRUE(renderer_.Render({beside, heading + 3}, &grey).ok());
      ASSERT_TRUE(extractor.Extract(grey, &current).status.ok());
      std::vector<BestTwoMatch> nearest;
      matcher.MatchBestTwo(current.descriptors, &nearest);
      std::vector<FilteredMatch> matches;
      FilterByDistance(nearest, MatchFilterOptions{}.distance_factor, &matches);
      FilterBySize(current, keyframe, SegmentEnd::kEnd, 0, &matches);
      const LateralOffsetEstimate e = EstimateOffsetByEpipole(current, keyframe, matches, focal_px, options);
      ++cases;
      if (!e.valid) continue;
      ++read;
      right_side += e.offset_ratio * side > 0 ? 1 : 0;
      errors.push_back(std::abs(e.offset_ratio - side / 2));
      EXPECT_NEAR(e.heading_deg, 3, 0.5);
    }
  }
  ASSERT_GE(cases, 8);
  EXPECT_GE(read, cases * 2 / 3) << "near points are there on most legs";
  EXPECT_GE(right_side, read * 9 / 10);
  std::nth_element(errors.begin(), errors.begin() + static_cast<long>(errors.size() / 2), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.06) << "median error of d / a";
}

TEST_F(SimRendering, LightingAndOccludersChangeTheFrame) {
  cv::Mat taught, relit, occluded;
  const CameraPose pose{world_.route().front(), 20};
  ASSERT_TRUE(renderer_.Render(pose, &taught).ok());
  ASSERT_TRUE(renderer_.SetLighting(ChangedLighting()).ok());
  ASSERT_TRUE(renderer_.Render(pose, &relit).ok());
  EXPECT_LT(cv::mean(relit)[0], cv::mean(taught)[0] - 10) << "darker exposure";
  Lighting bad;
  bad.sun_elevation_deg = -5;
  EXPECT_FALSE(renderer_.SetLighting(bad).ok());
  ASSERT_TRUE(renderer_.SetLighting({}).ok());
  // A van parked 6 m ahead of the camera covers part of the view.
  const double psi = pose.heading_deg * M_PI / 180;
  Box van;
  van.centre = {pose.position.x + 6 * std::sin(psi), pose.position.y + 6 * std::cos(psi), 0};
  van.centre.z = world_.TerrainHeight(van.centre.x, van.centre.y) + 1.1;
  van.half_size = {1.0, 2.2, 1.1};
  ASSERT_TRUE(renderer_.Render(pose, &occluded, nullptr, {van}).ok());
  cv::Mat difference, changed;
  cv::absdiff(taught, occluded, difference);
  cv::compare(difference, 20, changed, cv::CMP_GT);
  EXPECT_GT(cv::countNonZero(changed), static_cast<int>(taught.total() / 20)) << "the van hides part of the view";
  ASSERT_TRUE(renderer_.Render(pose, &relit).ok());
  EXPECT_EQ(cv::norm(taught, relit, cv::NORM_INF), 0) << "occluders last one frame only";
}

// Drawing only the tiles in view, nearest first, must not change the
// picture: on the forest of world seed 1, from points along its route,
// looking four ways each. Where two surfaces meet at one depth (a crown on
// its trunk, a rock in the ground) the first drawn keeps the pixel, so a
// pixel or so per frame may differ (one pixel in 3 of 48 frames here),
// never a tree.
TEST(SimRenderingOrder, DrawingTheVisibleTilesNearFirstKeepsThePicture) {
  WorldOptions options;
  options.seed = 1;
  options.route_from_seed = true;
  const World world(options);
  ASSERT_TRUE(world.status().ok()) << world.status().ToString();
  CameraOptions camera;
  camera.noise_sigma = 0;
  Renderer everything, visible;
  const Status status = everything.Init(world, camera, DrawOrder::kEverything);
  if (status.code() == StatusCode::kFailedPrecondition) GTEST_SKIP() << status.message();
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_TRUE(visible.Init(world, camera, DrawOrder::kVisibleNearFirst).ok());
  int frames = 0, changed_pixels = 0;
  for (const Vec3& waypoint : world.route()) {
    for (double heading : {0.0, 90.0, 180.0, 270.0}) {
      cv::Mat a, b;
      ASSERT_TRUE(everything.Render({waypoint, heading + 17}, &a).ok());
      ASSERT_TRUE(visible.Render({waypoint, heading + 17}, &b).ok());
      cv::Mat difference;
      cv::absdiff(a, b, difference);
      const int changed = cv::countNonZero(difference);
      EXPECT_LE(changed, 3) << "at " << waypoint.x << ", " << waypoint.y << " heading " << heading + 17;
      changed_pixels += changed;
      ++frames;
    }
  }
  EXPECT_GE(frames, 16);
  EXPECT_LE(changed_pixels, frames / 4) << "over " << frames << " frames";
}

TEST(SimScenarios, HaveNamesThatParseBack) {
  for (Scenario s : kAllScenarios) {
    Scenario parsed = Scenario::kNominal;
    ASSERT_TRUE(ParseScenario(ScenarioName(s), &parsed)) << ScenarioName(s);
    EXPECT_EQ(parsed, s);
  }
  Scenario parsed;
  EXPECT_FALSE(ParseScenario("sideways", &parsed));
  const World world;
  std::vector<Sample> taught;
  for (int i = 0; i < 100; ++i) taught.push_back({i * 0.5, {0, -40.0 + i * 0.5, 2}, 0, 0, ""});
  const std::vector<Box> a = OccludersAt(world, taught, 0), b = OccludersAt(world, taught, 1.5);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  EXPECT_NE(a[0].centre.x, b[0].centre.x) << "they move across the path";
  EXPECT_TRUE(OccludersAt(world, {}, 0).empty());
}

// A taught path that passes one place twice: a leg east at 2 m, a turn on
// the spot at its end, and a later leg north at 4 m across the first one's
// middle. A pose is measured against the pass it is flying.
TEST(FlightErrors, APoseIsMeasuredAgainstThePassItFlies) {
  std::vector<Sample> taught;
  for (int i = 0; i <= 100; ++i) taught.push_back({.position = {0.1 * i, 0, 2}, .heading_deg = 90});
  for (int h = 90; h >= 0; h -= 5) taught.push_back({.position = {10, 0, 2}, .heading_deg = static_cast<double>(h)});
  for (int i = 0; i <= 100; ++i) taught.push_back({.position = {5, -5 + 0.1 * i, 4}, .heading_deg = 0});
  const auto pose = [&](Vec3 at, double heading) { return taught[NearestTaughtPose(taught, at, heading)]; };
  EXPECT_EQ(pose({5, 0.1, 3.8}, 0).position.z, 4) << "the later, higher pass";
  EXPECT_EQ(pose({5, 0.1, 2.3}, 90).position.z, 2) << "the first pass";
  EXPECT_EQ(pose({10, 0, 2}, 44).heading_deg, 45) << "the turn on the spot, where the heading is";
  const Sample on_the_leg = pose({3, 0.5, 2.4}, 110);  // 20 degrees off the leg's heading
  EXPECT_NEAR(on_the_leg.position.x, 3, 0.05) << "a heading error does not pull the pose along the leg";
  EXPECT_EQ(on_the_leg.heading_deg, 90);
}

TEST_F(SimRendering, AShortRouteIsTaughtAndRepeated) {
  SimOptions options;
  options.world.route = {{0, -40, 2.0}, {3, -28, 2.2}, {0, -16, 2.5}};
  options.camera.noise_sigma = 1.0;
  options.navigator.repeat.speed.cruise_speed_mps = 1.0;
  options.timeout_s = 120;  // the route takes about 30 s; a broken navigator fails fast
  const std::string route =
      (std::filesystem::temp_directory_path() / ("retrace_sim_" + std::to_string(getpid()) + ".route")).string();
  const TeachRun teach = SimulateTeach(options, route);
  ASSERT_TRUE(teach.status.ok()) << teach.status.ToString();
  EXPECT_GE(teach.keyframes, 3);
  const RepeatRun repeat = SimulateRepeat(options, route, teach.path, Scenario::kNominal);
  std::filesystem::remove(route);
  ASSERT_TRUE(repeat.status.ok()) << repeat.status.ToString();
  // Completed by the honest definition (issue 18): stopped within 1 m of
  // the taught end, never 3 m off the path. Before the final keyframe was
  // judged on parallax it "finished" 3.9 m short (ReachOptions).
  EXPECT_TRUE(repeat.completed) << repeat.verdict.why;
  EXPECT_LT(repeat.verdict.end_error_m, 1.0);
  EXPECT_LT(repeat.cross_track_mean_m, 0.5);
  EXPECT_LT(repeat.cross_track_max_m, 1.5);
  EXPECT_LT(repeat.altitude_rms_m, 0.3);
}

}  // namespace
}  // namespace retrace::sim

// The simulator's harsher conditions and drawn routes (issue 18, parts 2
// and 3): what each one changes, measured without a flight.
#include <cmath>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/core/angles.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/sim/route_drawing.h"
#include "retrace/sim/scenario.h"
#include "retrace/sim/simulation.h"

namespace retrace::sim {
namespace {

TEST(SimRouteDrawing, DrawsRoutesOfTheShapeAsked) {
  const RouteDrawingOptions o;
  ASSERT_TRUE(o.Check().ok());
  const double valley = WorldOptions{}.valley_radius_m;
  for (std::uint64_t seed = 1; seed <= 150; ++seed) {
    const std::vector<Vec3> route = DrawRoute(seed, valley);
    ASSERT_GE(route.size(), 5u) << "seed " << seed;
    const RouteShape shape = MeasureRoute(route);
    EXPECT_GE(shape.length_m, o.min_length_m) << seed;
    EXPECT_LE(shape.length_m, o.max_length_m) << seed;
    EXPECT_GE(shape.legs, o.min_legs) << seed;
    EXPECT_LE(shape.legs, o.max_legs) << seed;
    EXPECT_GE(shape.min_turn_deg, o.min_turn_deg - 1e-6) << seed;
    EXPECT_GE(shape.max_turn_deg, o.hairpin_deg - 1e-6) << seed << ": a hairpin";
    EXPECT_LE(shape.max_turn_deg, o.max_turn_deg + 1e-6) << seed;
    EXPECT_GE(shape.crossings, 1) << seed;
    EXPECT_GE(shape.widest_crossing_deg, 30) << seed;
    EXPECT_GE(shape.climbs_in_place, 1) << seed;
    EXPECT_LE(shape.max_climb_m, o.max_climb_m + 1e-9) << seed;
    for (const Vec3& w : route) {
      EXPECT_LE(std::hypot(w.x, w.y), valley - o.valley_margin_m + 1e-9) << seed;
      EXPECT_GE(w.z, o.min_altitude_m) << seed;
      EXPECT_LE(w.z, o.max_altitude_m) << seed;
    }
  }
  EXPECT_EQ(MeasureRoute(DrawRoute(9, valley)).length_m, MeasureRoute(DrawRoute(9, valley)).length_m);
  EXPECT_NE(MeasureRoute(DrawRoute(9, valley)).length_m, MeasureRoute(DrawRoute(10, valley)).length_m);
  RouteDrawingOptions bad;
  bad.hairpin_deg = 175;
  EXPECT_FALSE(bad.Check().ok());
}

TEST(SimRouteDrawing, MeasuresAHandMadeRoute) {
  // A square with a climb in place at its second corner; its last leg
  // crosses the first at right angles.
  const std::vector<Vec3> route = {{0, 0, 2}, {0, 20, 2}, {0, 20, 4}, {20, 20, 4}, {20, 10, 3}, {-5, 10, 3}};
  const RouteShape shape = MeasureRoute(route);
  EXPECT_EQ(shape.legs, 4);
  EXPECT_EQ(shape.climbs_in_place, 1);
  EXPECT_NEAR(shape.length_m, 20 + 20 + 10 + 25, 1e-9);
  EXPECT_NEAR(shape.min_turn_deg, 90, 1e-9);
  EXPECT_NEAR(shape.max_turn_deg, 90, 1e-9);
  EXPECT_EQ(shape.crossings, 1);
  EXPECT_NEAR(shape.widest_crossing_deg, 90, 1e-9);
  EXPECT_NEAR(shape.max_climb_m, 2, 1e-9);
}

TEST(SimWorld, ASeedDrawsItsRouteLandscapeAndPassages) {
  std::set<Landscape> seen;
  const World mixed;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    WorldOptions options;
    options.seed = seed;
    options.route_from_seed = true;
    ASSERT_TRUE(options.Check().ok());
    const World world(options);
    seen.insert(world.landscape());
    const RouteShape shape = MeasureRoute(world.route());
    EXPECT_GE(shape.length_m, 150) << seed;
    // Passages: objects close either side of the route, which the
    // scattered ones keep clear of.
    std::vector<Vec3> path;
    for (const Vec3& w : world.route()) path.push_back(w);
    int close = 0;
    for (const Box& r : world.rocks()) close += DistanceToPath(path, r.centre.x, r.centre.y) < 3.5 ? 1 : 0;
    for (const Tree& t : world.trees()) close += DistanceToPath(path, t.base.x, t.base.y) < 3.5 ? 1 : 0;
    EXPECT_GE(close, 4) << seed << ": at least two passages";
    if (world.landscape() == Landscape::kForest) {
      EXPECT_GT(world.trees().size(), 2 * mixed.trees().size());
    }
    if (world.landscape() == Landscape::kOpenField) {
      EXPECT_LT(world.rocks().size(), mixed.rocks().size() / 4);
    }
  }
  EXPECT_EQ(seen.size(), 4u) << "seeds 1-4 draw each landscape once";
  WorldOptions first;
  first.seed = 1;
  first.route_from_seed = true;
  EXPECT_EQ(World(first).landscape(), Landscape::kForest) << "as world.cc's comment says";
  EXPECT_EQ(mixed.landscape(), Landscape::kMixed) << "the default world stays as it is";
  WorldOptions cramped;
  cramped.route_from_seed = true;
  cramped.valley_radius_m = 12;
  ASSERT_TRUE(cramped.Check().ok());
  const World small(cramped);
  EXPECT_NE(small.status().message().find("could draw no route in a valley of 12 m"), std::string::npos)
      << small.status().ToString();
  EXPECT_TRUE(mixed.status().ok());
  WorldOptions both;
  both.route_from_seed = true;
  both.route = {{0, 0, 2}, {0, 10, 2}};
  EXPECT_FALSE(both.Check().ok());
  Landscape parsed;
  for (Landscape l : kAllLandscapes) EXPECT_TRUE(ParseLandscape(LandscapeName(l), &parsed) && parsed == l);
  EXPECT_FALSE(ParseLandscape("desert", &parsed));
}

TEST(SimScenarios, EachSaysWhatItChanges) {
  std::set<std::string> names;
  for (Scenario s : kAllScenarios) names.insert(ScenarioName(s));
  EXPECT_EQ(names.size(), std::size(kAllScenarios));
  const ScenarioConditions far = ConditionsOf(Scenario::kFarOffset);
  EXPECT_EQ(far.start_right_m, 3);
  EXPECT_EQ(far.start_yaw_deg, 45);
  const ScenarioConditions wind = ConditionsOf(Scenario::kWind);
  EXPECT_LE(std::hypot(wind.wind.x, wind.wind.y) + wind.max_gust_mps, 2.0 + 1e-9) << "gusts up to 2 m/s";
  EXPECT_GT(wind.max_gust_mps, 0);
  const ScenarioConditions drift = ConditionsOf(Scenario::kSensorDrift);
  EXPECT_EQ(drift.heading_bias_deg, 15);
  EXPECT_NEAR(drift.altitude_drift_mps * 60, 0.5, 1e-12);
  EXPECT_EQ(ConditionsOf(Scenario::kSlowCamera).frame_rate_hz, 10);
  EXPECT_NE(ConditionsOf(Scenario::kFaster).speed_factor, 1);
  const Lighting dusk = *ConditionsOf(Scenario::kDusk).lighting;
  EXPECT_EQ(dusk.brightness, 0.5);
  EXPECT_NEAR(std::abs(AngleDifferenceDegrees(dusk.sun_azimuth_deg, Lighting{}.sun_azimuth_deg)), 150, 1e-9);
  EXPECT_LT(dusk.sun_elevation_deg, 15);
  EXPECT_LT(ConditionsOf(Scenario::kHaze).lighting->visibility_m, 100);
  EXPECT_TRUE(ConditionsOf(Scenario::kPoorCamera).camera.any());
  EXPECT_FALSE(ConditionsOf(Scenario::kNominal).camera.any());
  EXPECT_FALSE(ConditionsOf(Scenario::kNominal).disturbed_at_start);
  EXPECT_TRUE(ConditionsOf(Scenario::kKidnapped).kidnapped);
}

double GradientEnergy(const cv::Mat& grey, int dx, int dy) {
  cv::Mat g;
  cv::Sobel(grey, g, CV_32F, dx, dy);
  return cv::norm(g, cv::NORM_L2SQR);
}

TEST(SimCamera, EffectsBlurWithTheYawAddNoiseAndHuntExposure) {
  cv::Mat texture(240, 320, CV_8U);
  cv::randu(texture, 40, 200);
  cv::GaussianBlur(texture, texture, cv::Size(3, 3), 0.8);
  CameraEffects blur;
  blur.exposure_s = 0.02;
  ASSERT_TRUE(blur.Check().ok());
  QuadrotorState yawing;
  yawing.yaw_rate_dps = 60;
  std::mt19937_64 random(1);
  // Stripes across the sweep fade; stripes along it stay.
  cv::Mat across(240, 320, CV_8U), along(240, 320, CV_8U);
  for (int r = 0; r < 240; ++r) {
    for (int c = 0; c < 320; ++c) {
      across.at<std::uint8_t>(r, c) = (c / 3) % 2 ? 200 : 50;
      along.at<std::uint8_t>(r, c) = (r / 3) % 2 ? 200 : 50;
    }
  }
  cv::Mat smeared_across = across.clone(), smeared_along = along.clone();
  ApplyCameraEffects(blur, yawing, 0, 400, &random, &smeared_across);
  ApplyCameraEffects(blur, yawing, 0, 400, &random, &smeared_along);
  EXPECT_LT(GradientEnergy(smeared_across, 1, 0), 0.3 * GradientEnergy(across, 1, 0)) << "smeared sideways";
  EXPECT_GT(GradientEnergy(smeared_along, 0, 1), 0.7 * GradientEnergy(along, 0, 1)) << "not up and down";
  cv::Mat still = texture.clone();
  ApplyCameraEffects(blur, QuadrotorState{}, 0, 400, &random, &still);
  EXPECT_EQ(cv::norm(still, texture, cv::NORM_INF), 0) << "no motion, no blur";

  CameraEffects hunting;
  hunting.gain_amplitude = 0.3;
  hunting.gain_period_s = 4;
  cv::Mat bright = texture.clone(), dark = texture.clone();
  ApplyCameraEffects(hunting, {}, 1, 400, &random, &bright);
  ApplyCameraEffects(hunting, {}, 3, 400, &random, &dark);
  EXPECT_NEAR(cv::mean(bright)[0] / cv::mean(dark)[0], 1.3 / 0.7, 0.1);

  CameraEffects noisy;
  noisy.noise_sigma = 4;
  cv::Mat flat(100, 100, CV_8U, cv::Scalar(128));
  ApplyCameraEffects(noisy, {}, 0, 400, &random, &flat);
  cv::Scalar mean, sigma;
  cv::meanStdDev(flat, mean, sigma);
  EXPECT_NEAR(sigma[0], 4, 0.5);
  CameraEffects bad;
  bad.gain_amplitude = 1.5;
  EXPECT_FALSE(bad.Check().ok());
}

TEST(SimSensors, CarryTheirBiasAndDrift) {
  SensorOptions options;
  options.heading_bias_deg = 15;
  options.heading_bias_drift_deg_per_sqrt_s = 0;
  options.altitude_drift_mps = 0.5 / 60;
  Sensors sensors(options);
  QuadrotorState s;
  s.heading_deg = 350;
  s.position.z = 3;
  double heading_error = 0, altitude = 0;
  for (int i = 0; i < 1200; ++i) {  // a minute at 20 Hz
    double h = 0;
    sensors.Read(s, 0.05, &h, &altitude);
    heading_error += AngleDifferenceDegrees(h, 350) / 1200;
  }
  EXPECT_NEAR(heading_error, 15, 0.2);
  EXPECT_NEAR(altitude - 3, 0.5, 0.2);
}

TEST(SimQuadrotor, GustsStayWithinTheirLimit) {
  const World world;
  QuadrotorOptions options;
  options.wind = {0.7, 0.7, 0};
  options.gust_mps = 5;
  options.max_gust_mps = 1;
  Quadrotor q(&world, options);
  QuadrotorState start;
  start.position = {0, 0, 5};
  q.Reset(start);
  Vec3 last = start.position;
  double fastest = 0;
  for (int i = 0; i < 2000; ++i) {
    q.Step({}, 0.05);
    fastest = std::max(fastest, std::hypot(q.state().position.x - last.x, q.state().position.y - last.y) / 0.05);
    last = q.state().position;
  }
  EXPECT_LE(fastest, 2.0 + 1e-9) << "1 m/s of wind and 1 m/s of gust at most";
  EXPECT_GT(fastest, 1.2) << "the gusts blow";
}

TEST(SimPilot, ClimbsInPlaceBeforeTheNextLeg) {
  const World world;
  const double ground = world.TerrainHeight(0, 10);
  const std::vector<Vec3> waypoints = {
      {0, 0, ground + 2}, {0, 10, ground + 2}, {0, 10, ground + 5}, {10, 10, ground + 5}};
  ScriptedPilot pilot(waypoints, 1.0);
  Quadrotor q(&world);
  q.Reset(pilot.Start());
  double lowest_on_last_leg = 1e9;
  for (int i = 0; i < 2000 && !pilot.done(); ++i) {
    const VelocityCommand c = pilot.Command(q.state());
    q.Step(c, 0.05);
    if (q.state().position.x > 3) lowest_on_last_leg = std::min(lowest_on_last_leg, q.state().position.z - ground);
  }
  EXPECT_TRUE(pilot.done());
  EXPECT_GT(lowest_on_last_leg, 4.6) << "the climb was made in place, before the leg";
}

// Snow lowers the ground's contrast; haze greys what is further away. Both
// leave the feature engine less to find than the default world at the
// same pose.
TEST(SimLandscapes, SnowAndHazeLeaveFewerFeatures) {
  auto render = [](const WorldOptions& options, const Lighting& lighting, cv::Mat* frame) {
    const World world(options);
    Renderer renderer;
    CameraOptions camera;
    camera.noise_sigma = 0;
    Status status = renderer.Init(world, camera);
    if (status.ok()) status = renderer.SetLighting(lighting);
    if (status.ok()) status = renderer.Render({world.route().front(), 20}, frame);
    return status;
  };
  // Features on the ground below the horizon, or in the whole frame.
  auto features = [](const cv::Mat& frame, bool ground_only) {
    FeatureSet set;
    EXPECT_TRUE(FeatureExtractor().Extract(frame, &set).status.ok());
    int n = 0;
    for (const Keypoint& k : set.keypoints) n += !ground_only || k.y > 220 ? 1 : 0;
    return static_cast<double>(n);
  };
  cv::Mat clear, snow, hazy;
  const Status status = render({}, {}, &clear);
  if (status.code() == StatusCode::kFailedPrecondition) GTEST_SKIP() << status.message();
  ASSERT_TRUE(status.ok()) << status.ToString();
  WorldOptions snowy;
  snowy.landscape = Landscape::kSnow;
  ASSERT_TRUE(render(snowy, {}, &snow).ok());
  ASSERT_TRUE(render({}, *ConditionsOf(Scenario::kHaze).lighting, &hazy).ok());
  cv::Scalar mean, clear_sigma, snow_sigma;
  const cv::Rect ground(100, 260, 440, 100);  // in front, where the near features are
  cv::meanStdDev(clear(ground), mean, clear_sigma);
  cv::meanStdDev(snow(ground), mean, snow_sigma);
  EXPECT_LT(snow_sigma[0], 0.5 * clear_sigma[0]) << "snow: low contrast";
  EXPECT_GT(cv::mean(snow)[0], cv::mean(clear)[0] + 20) << "and white";
  // Measured: clear 657 (130 on the ground), snow 592 (13), haze 256 (61).
  EXPECT_LT(features(snow, true), 0.6 * features(clear, true));
  EXPECT_LT(features(hazy, false), 0.8 * features(clear, false));
}

}  // namespace
}  // namespace retrace::sim

#include "retrace/navigator/navigator.h"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "retrace/navigator/navigator_options.h"
#include "retrace/route/route_store.h"
#include "src/testing/synthetic_flight.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 40;
constexpr double kHeading = 90, kAltitude = 2;

// A zoom flight into graf1.png (forward motion: features grow), taught and
// repeated through the navigator as every vehicle does.
class NavigatorFlight : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = testing::LoadOpenCvSample("graf1.png");
    if (scene_.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
    route_ = (fs::temp_directory_path() / ("retrace_navigator_" + std::to_string(getpid()) + ".route")).string();
    fs::remove(route_);
  }
  void TearDown() override {
    if (!route_.empty()) fs::remove(route_);
  }
  cv::Mat Frame(int i, cv::Size size = {640, 480}) const { return testing::FlightFrame(scene_, i, size, 0.02); }
  static NavigatorOptions SmallIndex() {
    NavigatorOptions options;
    options.repeat.index.vocabulary_size = 512;
    options.repeat.index.training_descriptors = 5000;
    return options;
  }
  void Teach(Navigator* navigator, const std::string& path) {
    ASSERT_TRUE(navigator->StartTeach(path, false, {{"source", "navigator test"}}).ok());
    for (int i = 0; i < kFrames; ++i) {
      const double t = 0.05 * i;
      navigator->OnTelemetry({t, kHeading, kAltitude});
      const FrameResult result = navigator->OnFrame(Frame(i), t);
      ASSERT_TRUE(result.status.ok()) << result.status.ToString();
      EXPECT_FALSE(result.has_command) << "teaching never commands the vehicle";
      EXPECT_EQ(result.mode, NavigatorMode::kTeaching);
    }
    TeachTotals totals;
    ASSERT_TRUE(navigator->StopTeach(&totals).ok());
    EXPECT_EQ(totals.frames, kFrames);
    EXPECT_GE(totals.keyframes, 3);
  }
  // Repeats from the start with frames of `size`; returns the last result.
  FrameResult Repeat(Navigator* navigator, cv::Size size, double heading, int* commanded) {
    EXPECT_TRUE(navigator->StartRepeat(route_, 0).ok());
    FrameResult result;
    for (int i = 0; i < kFrames + 20; ++i) {
      const double t = 100 + 0.05 * i;
      navigator->OnTelemetry({t, heading, kAltitude});
      result = navigator->OnFrame(Frame(std::min(i, kFrames - 1), size), t);
      EXPECT_TRUE(result.status.ok()) << result.status.ToString();
      EXPECT_TRUE(result.has_command);
      EXPECT_EQ(result.frame.size(), cv::Size(640, 480)) << "brought to the route's camera size";
      *commanded += result.command.forward_mps > 0 ? 1 : 0;
      if (result.state == RepeatState::kFinished) break;
    }
    return result;
  }
  cv::Mat scene_;
  std::string route_;
};

TEST(NavigatorOptionsCheck, NamesTheBadOptionBeforeAFlight) {
  NavigatorOptions options;
  options.repeat.control.eta1 = 1.5;
  Navigator navigator(options);
  EXPECT_NE(navigator.Check().message().find("eta1"), std::string::npos) << navigator.Check().message();
  EXPECT_FALSE(navigator.StartTeach("/tmp/x.route", true).ok());
  options = {};
  options.max_telemetry_age_s = 0;
  EXPECT_NE(Navigator(options).Check().message().find("max_telemetry_age"), std::string::npos);
  options = {};
  options.frames.min_coverage = 2;
  EXPECT_NE(Navigator(options).Check().message().find("min_coverage"), std::string::npos);
  EXPECT_TRUE(Navigator().Check().ok());
}

TEST_F(NavigatorFlight, ServicesInTheWrongStateSayWhy) {
  Navigator navigator;
  EXPECT_EQ(navigator.StopTeach().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(navigator.StopRepeat().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(navigator.Relocalize().message().find("needs a repeat"), std::string::npos);
  EXPECT_NE(navigator.StartTeach("", false).message().find("no route file"), std::string::npos);
  const Status missing = navigator.StartRepeat("/nonexistent/flight.route");
  EXPECT_NE(missing.message().find("/nonexistent/flight.route"), std::string::npos) << missing.message();
  EXPECT_EQ(navigator.mode(), NavigatorMode::kIdle);
  EXPECT_FALSE(navigator.OnFrame(Frame(0), 0).has_command) << "idle: no commands";
  ASSERT_TRUE(navigator.StartTeach(route_, false).ok());
  EXPECT_NE(navigator.StartRepeat(route_).message().find("while teaching"), std::string::npos);
  EXPECT_FALSE(navigator.repeat_route().has_value());
  const FrameResult no_telemetry = navigator.OnFrame(Frame(0), 0);
  EXPECT_NE(no_telemetry.status.message().find("no heading"), std::string::npos) << no_telemetry.status.message();
}

TEST_F(NavigatorFlight, RepeatsToTheEndAndHoversOnEveryFrameItCannotUse) {
  Navigator navigator(SmallIndex());
  Teach(&navigator, route_);
  int commanded = 0;
  const FrameResult end = Repeat(&navigator, {640, 480}, kHeading + 10, &commanded);
  EXPECT_EQ(end.state, RepeatState::kFinished);
  EXPECT_GT(commanded, kFrames / 2);
  const std::optional<RepeatRouteSummary> route = navigator.repeat_route();
  ASSERT_TRUE(route.has_value());
  EXPECT_EQ(route->image_width, 640);
  EXPECT_DOUBLE_EQ(route->start_heading_deg, kHeading);

  ASSERT_TRUE(navigator.StartTeach(route_ + ".x", false).code() == StatusCode::kFailedPrecondition);
  ASSERT_TRUE(navigator.StopRepeat().ok());
  ASSERT_TRUE(navigator.StartRepeat(route_, 0).ok());
  double t = 200;
  navigator.OnTelemetry({t, kHeading + 10, kAltitude});
  FrameResult turning = navigator.OnFrame(Frame(1), t);
  ASSERT_TRUE(turning.status.ok()) << turning.status.ToString();
  EXPECT_LT(turning.command.yaw_rate_dps, 0) << "turns back left towards the taught heading";
  // Stale telemetry, NaN, stamps going backwards, a frame that cannot be
  // fitted: each is a hover with its reason.
  auto expect_hover = [](const FrameResult& r, const char* reason) {
    EXPECT_NE(r.status.message().find(reason), std::string::npos) << reason << ": " << r.status.message();
    EXPECT_TRUE(r.has_command);
    EXPECT_EQ(r.command.forward_mps, 0);
    EXPECT_EQ(r.command.yaw_rate_dps, 0);
    EXPECT_EQ(r.command.vertical_mps, 0);
  };
  expect_hover(navigator.OnFrame(Frame(2), t + 5), "away from the frame");
  navigator.OnHeading(std::nan(""), t + 6);
  navigator.OnAltitude(kAltitude, t + 6);
  expect_hover(navigator.OnFrame(Frame(2), t + 6), "heading is not a finite");
  navigator.OnTelemetry({t + 7, kHeading, kAltitude});
  expect_hover(navigator.OnFrame(Frame(2), t - 1), "stamps must increase");  // before the last frame used
  expect_hover(navigator.OnFrame(Frame(2, {640, 60}), t + 7), "640x60");
  const FrameResult refused = navigator.OnFrame(cv::Mat(4, 4, CV_32F), t + 7.1);
  expect_hover(refused, "depth");
  EXPECT_EQ(refused.segment, 0) << "a refused frame still says where the engine is";
  // Readings no sensor gives: refused with the reading named, never flown on.
  navigator.OnTelemetry({t + 7.2, 1e300, kAltitude});
  expect_hover(navigator.OnFrame(Frame(2), t + 7.2), "a broken sensor");
  navigator.OnTelemetry({t + 7.3, kHeading, -1e300});
  expect_hover(navigator.OnFrame(Frame(2), t + 7.3), "altitude reads");
  expect_hover(navigator.OnFrame(Frame(2), 5e300), "not a time");
  expect_hover(navigator.OnFrame(Frame(2), 4e9), "away from the frame");  // a clock 90 years ahead
  navigator.OnTelemetry({t + 7.4, kHeading - 720, kAltitude});            // two turns below: the same heading
  const FrameResult wrapped = navigator.OnFrame(Frame(2), t + 7.4);
  EXPECT_TRUE(wrapped.status.ok()) << wrapped.status.ToString();
  EXPECT_LT(std::abs(wrapped.command.yaw_rate_dps), 30) << "-630 degrees is read as 90";
  // The ground speed is optional: with one the engine reckons the distance
  // flown; a stale, missing or absurd one is none, and no frame is refused.
  navigator.OnTelemetry({t + 7.5, kHeading, kAltitude, 0.5});
  const FrameResult reckoned = navigator.OnFrame(Frame(2), t + 7.5);
  EXPECT_TRUE(reckoned.status.ok()) << reckoned.status.ToString();
  EXPECT_GE(reckoned.odometer_fix_keyframe, 0) << "the ground speed did not reach the engine";
  navigator.OnTelemetry({t + 7.6, kHeading, kAltitude});  // no new ground speed: the last one is still fresh
  EXPECT_GE(navigator.OnFrame(Frame(2), t + 7.6).odometer_fix_keyframe, 0);
  // With both axes the set-point is held over the ground: a vehicle
  // drifting right at 0.4 m/s is pushed left of what the engine asked.
  EXPECT_FALSE(reckoned.ground_velocity.active) << "no sideways ground speed, no loop";
  navigator.OnTelemetry({t + 7.65, kHeading, kAltitude, 0.5, 0.4});
  const FrameResult held = navigator.OnFrame(Frame(2), t + 7.65);
  ASSERT_TRUE(held.status.ok()) << held.status.ToString();
  EXPECT_TRUE(held.ground_velocity.active);
  EXPECT_LT(held.ground_velocity.lateral_mps, 0);
  EXPECT_DOUBLE_EQ(held.command.lateral_mps, held.lateral_speed_mps + held.ground_velocity.lateral_mps);
  // A frame that cannot be used, with the heading and ground velocity
  // fresh, is a hover over the ground: the drift is pushed back, nothing
  // else moves (the frames refused above, without a ground velocity, were
  // hovers of zero).
  navigator.OnTelemetry({t + 7.66, kHeading, kAltitude, 0.0, 0.4});
  const FrameResult held_hover = navigator.OnFrame(Frame(2, {640, 60}), t + 7.66);
  EXPECT_FALSE(held_hover.status.ok());
  EXPECT_TRUE(held_hover.has_command);
  EXPECT_TRUE(held_hover.ground_velocity.active);
  EXPECT_LT(held_hover.command.lateral_mps, 0) << "a hover through the air would drift on to the right";
  EXPECT_DOUBLE_EQ(held_hover.command.lateral_mps, held_hover.ground_velocity.lateral_mps);
  EXPECT_EQ(held_hover.command.yaw_rate_dps, 0);
  EXPECT_EQ(held_hover.command.vertical_mps, 0);
  for (double absurd : {1e9, -1e9}) {
    navigator.OnGroundVelocity(absurd, absurd, t + 7.7);
    navigator.OnTelemetry({t + 7.7, kHeading, kAltitude});
    const FrameResult unknown = navigator.OnFrame(Frame(2), t + 7.7 + (absurd > 0 ? 0 : 0.01));
    EXPECT_TRUE(unknown.status.ok()) << unknown.status.ToString();
    EXPECT_EQ(unknown.odometer_fix_keyframe, -1) << absurd << " m/s was taken for a ground speed";
    EXPECT_FALSE(unknown.ground_velocity.active) << absurd << " m/s was flown on";
  }
  navigator.OnGroundVelocity(std::nan(""), std::nan(""), t + 7.8);
  navigator.OnTelemetry({t + 7.8, kHeading, kAltitude});
  EXPECT_EQ(navigator.OnFrame(Frame(2), t + 7.8).odometer_fix_keyframe, -1) << "NaN taken for a ground speed";
  navigator.OnTelemetry({t + 8, kHeading, kAltitude});
  cv::Mat colour;
  cv::cvtColor(Frame(2), colour, cv::COLOR_GRAY2BGR);
  EXPECT_TRUE(navigator.OnFrame(colour, t + 8).status.ok()) << "colour frames are made grey";
  ASSERT_TRUE(navigator.StopRepeat().ok());
  EXPECT_FALSE(navigator.OnFrame(Frame(2), t + 9).has_command) << "idle: no commands";
}

// Lost, the engine flies on blind at the lost speed while it searches;
// after hover_when_lost_s of frame stamps the navigator hovers instead
// (still turning to the taught heading), and flies again once it tracks.
TEST_F(NavigatorFlight, HoversOnceLostForLongerThanItsRuleAndFliesAgainWhenItTracks) {
  NavigatorOptions options = SmallIndex();
  options.hover_when_lost_s = 2.02;  // between frames: 0.05 s apart
  Navigator navigator(options);
  Teach(&navigator, route_);
  ASSERT_TRUE(navigator.StartRepeat(route_, 0).ok());
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));  // no features: lost
  int flown_blind = 0, hovered = 0;
  double t = 300;
  for (int i = 0; i < 60; ++i) {
    t = 300 + 0.05 * i;
    navigator.OnTelemetry({t, kHeading + 20, kAltitude});
    const FrameResult r = navigator.OnFrame(blank, t);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    ASSERT_NE(r.state, RepeatState::kTracking);
    EXPECT_NEAR(r.lost_for_s, t - 300, 1e-9);
    EXPECT_EQ(r.hovering_lost, i > 40) << i;
    if (!r.hovering_lost) {
      flown_blind += r.command.forward_mps > 0 && r.command.yaw_rate_dps < 0 ? 1 : 0;
    } else {
      // Still over the ground, turning back to the taught heading.
      hovered += r.command.forward_mps == 0 && r.command.lateral_mps == 0 && r.command.yaw_rate_dps < 0 ? 1 : 0;
      EXPECT_GT(r.forward_speed_mps, 0) << "the engine's wish is still reported";
    }
  }
  EXPECT_EQ(flown_blind, 41) << "the first 2 s, frames at 0 to 2.0 s, fly the taught heading at the lost speed";
  EXPECT_EQ(hovered, 19);
  t += 0.05;
  navigator.OnTelemetry({t, kHeading, kAltitude});
  const FrameResult found = navigator.OnFrame(Frame(1), t);
  ASSERT_TRUE(found.status.ok()) << found.status.ToString();
  ASSERT_EQ(found.state, RepeatState::kTracking) << "the global search finds the route's own view";
  EXPECT_EQ(found.lost_for_s, 0);
  EXPECT_FALSE(found.hovering_lost);
  EXPECT_GT(found.command.forward_mps, 0);
  options.hover_when_lost_s = 0;
  EXPECT_NE(Navigator(options).Check().message().find("hover_when_lost_s"), std::string::npos);
}

TEST_F(NavigatorFlight, SaysWhatTheSensorBiasEstimatorHasLearnt) {
  // The compass reads 10 degrees more than at teach while the views say
  // the vehicle faces as taught: the estimator learns an offset, and every
  // frame's result carries it.
  const auto largest_bias = [&](bool learn) {
    NavigatorOptions options = SmallIndex();
    options.repeat.sensor_bias.enabled = learn;
    Navigator navigator(options);
    Teach(&navigator, route_);
    EXPECT_TRUE(navigator.StartRepeat(route_, 0).ok());
    double largest = 0;
    for (int i = 0; i < kFrames; ++i) {
      const double t = 100 + 0.05 * i;
      navigator.OnTelemetry({t, kHeading + 10, kAltitude});
      const FrameResult result = navigator.OnFrame(Frame(i), t);
      EXPECT_TRUE(result.status.ok()) << result.status.ToString();
      if (std::abs(result.heading_bias_deg) > std::abs(largest)) largest = result.heading_bias_deg;
      if (result.state == RepeatState::kFinished) break;
    }
    fs::remove(route_);
    return largest;
  };
  EXPECT_GT(largest_bias(true), 1);
  EXPECT_EQ(largest_bias(false), 0);
}

TEST_F(NavigatorFlight, FliesARouteTaughtAt640x480FromA1280x720Camera) {
  Navigator navigator(SmallIndex());
  Teach(&navigator, route_);
  int commanded = 0;
  const FrameResult end = Repeat(&navigator, {1280, 720}, kHeading, &commanded);
  EXPECT_EQ(end.state, RepeatState::kFinished) << "the 16:9 camera sees the taught view's middle rows";
  EXPECT_GT(commanded, kFrames / 2);
}

TEST_F(NavigatorFlight, TeachesASecondRouteInTheSameNavigator) {
  Navigator navigator;
  Teach(&navigator, route_);
  const std::string second = route_ + ".second";
  fs::remove(second);
  Teach(&navigator, second);
  RouteReader reader;
  ASSERT_TRUE(reader.Open(second).ok());
  EXPECT_GE(reader.keyframes(), 3);
  EXPECT_EQ(reader.info().metadata.at("source"), "navigator test");
  fs::remove(second);
}

TEST_F(NavigatorFlight, TeachesACameraWiderThanARouteStoresAtTheLargestSizeThatFits) {
  // 6000 x 1500: wider than the feature codec's 4096 px. The route keeps
  // the view at 4095 x 1024 (aspect kept) instead of failing every frame.
  Navigator navigator(SmallIndex());
  ASSERT_TRUE(navigator.StartTeach(route_, false).ok());
  for (int i = 0; i < 6; ++i) {
    navigator.OnTelemetry({0.1 * i, kHeading, kAltitude});
    const FrameResult result = navigator.OnFrame(Frame(i * 6, {6000, 1500}), 0.1 * i);
    ASSERT_TRUE(result.status.ok()) << result.status.ToString();
    EXPECT_EQ(result.frame.size(), cv::Size(kMaxRouteImageSide, 1024));
  }
  ASSERT_TRUE(navigator.StopTeach().ok());
  RouteReader reader;
  ASSERT_TRUE(reader.Open(route_).ok());
  EXPECT_EQ(reader.info().image_width, kMaxRouteImageSide);
  EXPECT_EQ(reader.info().image_height, 1024);
  EXPECT_GE(reader.keyframes(), 2);
}

// Frames are prepared outside the lock the services take, so a stop or a
// start may land while one is prepared: that frame is dropped with the
// reason and the next one is the new run's. Big frames (most of their
// time is preparation) make such landings likely; the repeat is
// stopped and started again until a few frames were caught that way.
TEST_F(NavigatorFlight, AFrameWhoseRepeatStoppedWhileItWasPreparedIsDropped) {
  const cv::Size big(2048, 1536);  // taught at this size, so repeat frames are extracted at it
  Navigator navigator(SmallIndex());
  ASSERT_TRUE(navigator.StartTeach(route_, false).ok());
  for (int i = 0; i < 4; ++i) {
    navigator.OnTelemetry({0.1 * i, kHeading, kAltitude});
    ASSERT_TRUE(navigator.OnFrame(Frame(i * 8, big), 0.1 * i).status.ok());
  }
  ASSERT_TRUE(navigator.StopTeach().ok());
  ASSERT_TRUE(navigator.StartRepeat(route_, 0).ok());
  std::atomic<bool> done{false};
  std::atomic<int> frames{0};
  std::atomic<int> dropped{0}, used{0}, unexpected{0};
  std::thread camera([&] {
    for (int i = 0; !done; ++i) {
      const double t = 100 + 0.05 * i;
      navigator.OnTelemetry({t, kHeading, kAltitude});
      const FrameResult result = navigator.OnFrame(Frame(i % 24, big), t);
      ++frames;
      if (result.mode == NavigatorMode::kIdle) continue;
      if (result.status.ok()) {
        ++used;
      } else if (result.status.message().find("stopped repeating while this frame was prepared") != std::string::npos) {
        ++dropped;
        EXPECT_TRUE(result.command.forward_mps == 0 && result.command.yaw_rate_dps == 0) << "dropped: hover";
      } else {
        ++unexpected;
        ADD_FAILURE() << result.status.ToString();
      }
    }
  });
  // Under a sanitizer on a loaded machine a frame takes a second or more,
  // so the stops go on until three drops or two minutes; one drop is what
  // the test needs. The wait sleeps rather than spins: a spinning test
  // thread takes the core the camera thread prepares on.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  for (int cycle = 0; cycle < 200 && dropped < 3 && std::chrono::steady_clock::now() < deadline; ++cycle) {
    const int before = frames;
    // The next frame is on its way.
    while (frames == before && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const bool restarted = navigator.StopRepeat().ok() && navigator.StartRepeat(route_, 0).ok();
    EXPECT_TRUE(restarted);
    if (!restarted) break;  // the camera thread is joined below either way
  }
  done = true;
  camera.join();
  EXPECT_GE(dropped, 3) << "a stop during preparation drops the frame, every time";
  EXPECT_GT(used, 0) << "frames between the stops are flown";
  EXPECT_EQ(unexpected, 0);
  EXPECT_TRUE(navigator.StopRepeat().ok());
}

// A teach stopped while a frame (or a keyframe's parts) is being prepared
// keeps every keyframe committed before, and the route is whole.
TEST_F(NavigatorFlight, ATeachStoppedWhileAFrameIsPreparedKeepsAWholeRoute) {
  const cv::Size big(2048, 1536);
  Navigator navigator(SmallIndex());
  ASSERT_TRUE(navigator.StartTeach(route_, false).ok());
  std::atomic<int> keyframes{0};
  std::atomic<bool> done{false};
  std::thread camera([&] {
    for (int i = 0; !done; ++i) {
      const double t = 0.1 * i;
      navigator.OnTelemetry({t, kHeading, kAltitude});
      const FrameResult result = navigator.OnFrame(Frame(i * 4 % 40, big), t);
      if (result.mode == NavigatorMode::kTeaching && result.status.ok()) keyframes = result.keyframes;
      if (result.mode == NavigatorMode::kTeaching && !result.status.ok()) {
        EXPECT_NE(result.status.message().find("stopped teaching while this frame was prepared"), std::string::npos)
            << result.status.message();
      }
    }
  });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (keyframes < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));  // not a spin: the camera thread needs the core
  }
  TeachTotals totals;
  const Status stopped = navigator.StopTeach(&totals);
  done = true;
  camera.join();
  ASSERT_TRUE(stopped.ok()) << stopped.ToString();
  RouteReader reader;
  ASSERT_TRUE(reader.Open(route_).ok());
  EXPECT_EQ(reader.keyframes(), totals.keyframes);
  EXPECT_GE(totals.keyframes, 3);
}

}  // namespace
}  // namespace retrace

#include "ros/src/navigator.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "retrace/route/route_store.h"
#include "retrace/sim/renderer.h"
#include "retrace/sim/world.h"

namespace retrace::ros_adapter {
namespace {

namespace fs = std::filesystem;

class RosNavigator : public ::testing::Test {
 protected:
  void SetUp() override {
    const Status status = renderer_.Init(world_);
    if (status.code() == StatusCode::kFailedPrecondition) GTEST_SKIP() << status.message();
    ASSERT_TRUE(status.ok()) << status.ToString();
    route_ = (fs::temp_directory_path() / ("retrace_navigator_" + std::to_string(getpid()) + ".route")).string();
    fs::remove(route_);
  }
  void TearDown() override {
    if (!route_.empty()) fs::remove(route_);
  }
  // A frame 1 m further along a straight line north of the route's start.
  cv::Mat FrameAt(double metres) {
    cv::Mat grey;
    const sim::Vec3 start = world_.route().front();
    EXPECT_TRUE(renderer_.Render({{start.x, start.y + metres, start.z}, 0}, &grey).ok());
    return grey;
  }
  // Teaches 12 m north through the navigator, as the node does.
  void Teach(Navigator* navigator) {
    ASSERT_TRUE(navigator->StartTeach(route_, false).ok());
    for (int i = 0; i <= 24; ++i) {
      const double t = 0.5 * i;
      navigator->OnHeading(0, t);
      navigator->OnAltitude(world_.route().front().z, t);
      const FrameResult result = navigator->OnFrame(FrameAt(0.5 * i), t);
      ASSERT_TRUE(result.status.ok()) << result.status.ToString();
      EXPECT_FALSE(result.has_command) << "teaching never commands the vehicle";
    }
    ASSERT_TRUE(navigator->StopTeach().ok());
  }
  sim::World world_;
  sim::Renderer renderer_;
  std::string route_;
};

TEST(RosNavigatorOptions, AreCheckedBeforeAFlight) {
  NavigatorOptions options;
  options.eta1 = 1.5;
  Navigator navigator(options);
  EXPECT_FALSE(navigator.Check().ok());
  EXPECT_FALSE(navigator.StartTeach("/tmp/x.route", true).ok());
  options = {};
  options.max_telemetry_age_s = 0;
  EXPECT_NE(Navigator(options).Check().message().find("max_telemetry_age"), std::string::npos);
  EXPECT_TRUE(Navigator().Check().ok());
}

TEST_F(RosNavigator, ServicesInTheWrongStateSayWhy) {
  Navigator navigator;
  EXPECT_EQ(navigator.StopTeach().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(navigator.StopRepeat().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(navigator.Relocalize().message().find("needs a repeat"), std::string::npos);
  EXPECT_NE(navigator.StartTeach("", false).message().find("no route file"), std::string::npos);
  const Status missing = navigator.StartRepeat("/nonexistent/flight.route");
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("/nonexistent/flight.route"), std::string::npos) << missing.message();
  EXPECT_EQ(navigator.mode(), Mode::kIdle);
  ASSERT_TRUE(navigator.StartTeach(route_, false).ok());
  EXPECT_NE(navigator.StartRepeat(route_).message().find("while teaching"), std::string::npos);
  EXPECT_EQ(navigator.mode(), Mode::kTeaching);
  // Idle frames and frames with no telemetry are not used, and say so.
  const FrameResult no_telemetry = navigator.OnFrame(FrameAt(0), 0);
  EXPECT_NE(no_telemetry.status.message().find("no heading"), std::string::npos);
}

TEST_F(RosNavigator, TeachesThenRepeatsWithCommandsAndHoversOnBadInput) {
  Navigator navigator;
  Teach(&navigator);
  {
    RouteReader reader;
    ASSERT_TRUE(reader.Open(route_).ok());
    EXPECT_GE(reader.keyframes(), 3);
  }

  ASSERT_TRUE(navigator.StartRepeat(route_).ok());
  const double z = world_.route().front().z;
  int commanded = 0;
  double t = 100;
  for (int i = 0; i < 10; ++i, t += 0.05) {
    navigator.OnHeading(10, t);  // turned right of the taught heading
    navigator.OnAltitude(z, t);
    const FrameResult result = navigator.OnFrame(FrameAt(1 + 0.1 * i), t);
    ASSERT_TRUE(result.status.ok()) << result.status.ToString();
    ASSERT_TRUE(result.has_command);
    commanded += result.forward_mps > 0 ? 1 : 0;
    EXPECT_LT(result.yaw_rate_dps, 0) << "turns back left towards the taught heading";
  }
  EXPECT_GT(commanded, 5);
  // Stale telemetry: hover.
  FrameResult stale = navigator.OnFrame(FrameAt(2), t + 5);
  EXPECT_FALSE(stale.status.ok());
  EXPECT_NE(stale.status.message().find("away from the frame"), std::string::npos) << stale.status.message();
  EXPECT_TRUE(stale.has_command);
  EXPECT_EQ(stale.forward_mps, 0);
  // NaN heading: hover, with a message naming it.
  navigator.OnHeading(std::nan(""), t + 6);
  navigator.OnAltitude(z, t + 6);
  FrameResult nan = navigator.OnFrame(FrameAt(2), t + 6);
  EXPECT_NE(nan.status.message().find("heading is not a finite"), std::string::npos) << nan.status.message();
  EXPECT_EQ(nan.forward_mps, 0);
  // A frame of another size mid-flight: refused, no crash, next one works.
  navigator.OnHeading(0, t + 7);
  navigator.OnAltitude(z, t + 7);
  cv::Mat small;
  cv::resize(FrameAt(2), small, {320, 180});
  FrameResult resized = navigator.OnFrame(small, t + 7);
  EXPECT_NE(resized.status.message().find("taught at 640x360"), std::string::npos) << resized.status.message();
  EXPECT_EQ(resized.forward_mps, 0);
  EXPECT_FALSE(navigator.OnFrame(FrameAt(2), t + 6.5).status.ok()) << "stamps going backwards";
  navigator.OnHeading(0, t + 8);
  navigator.OnAltitude(z, t + 8);
  EXPECT_TRUE(navigator.OnFrame(FrameAt(2), t + 8).status.ok());
  ASSERT_TRUE(navigator.StopRepeat().ok());
  EXPECT_FALSE(navigator.OnFrame(FrameAt(2), t + 9).has_command) << "idle: no commands";
}

}  // namespace
}  // namespace retrace::ros_adapter

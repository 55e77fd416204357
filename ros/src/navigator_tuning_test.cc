#include "ros/src/navigator_tuning.h"

#include <gtest/gtest.h>

namespace retrace::ros_adapter {
namespace {

TEST(RosNavigatorTuning, MakesANavigatorOrSaysWhichParameterIsWrong) {
  Status status;
  EXPECT_NE(MakeNavigator({}, &status), nullptr);
  EXPECT_TRUE(status.ok()) << status.ToString();
  NavigatorTuning tuning;
  tuning.eta1 = 1.5;
  EXPECT_EQ(MakeNavigator(tuning, &status), nullptr);
  EXPECT_NE(status.message().find("eta1"), std::string::npos) << status.message();
  tuning = {};
  tuning.frame_fit = "fill";
  EXPECT_EQ(MakeNavigator(tuning, &status), nullptr);
  EXPECT_NE(status.message().find("~frame_fit"), std::string::npos) << status.message();
  tuning = {};
  tuning.max_telemetry_age_s = 0;
  EXPECT_EQ(MakeNavigator(tuning, &status), nullptr);
  EXPECT_NE(status.message().find("max_telemetry_age"), std::string::npos) << status.message();
  tuning = {};
  tuning.frame_fit = "stretch";
  tuning.cruise_speed_mps = 1.0;
  const std::unique_ptr<Navigator> navigator = MakeNavigator(tuning, &status);
  ASSERT_NE(navigator, nullptr) << status.ToString();
  EXPECT_EQ(navigator->mode(), NavigatorMode::kIdle);
}

}  // namespace
}  // namespace retrace::ros_adapter

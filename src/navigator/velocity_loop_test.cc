#include "retrace/navigator/velocity_loop.h"

#include <cmath>

#include <gtest/gtest.h>

namespace retrace {
namespace {

TEST(VelocityLoop, TurnsAndClimbsTowardsTheTargetWithinItsLimits) {
  const Telemetry now{0, 350, 2.0};
  VelocityCommand c = ToVelocityCommand(10, 2.5, 0.6, now);
  EXPECT_DOUBLE_EQ(c.forward_mps, 0.6);
  EXPECT_DOUBLE_EQ(c.yaw_rate_dps, 30) << "20 degrees right across north, at 1.5 /s";
  EXPECT_DOUBLE_EQ(c.vertical_mps, 0.5);
  EXPECT_EQ(c.lateral_mps, 0);
  c = ToVelocityCommand(250, -5, 0.6, now);
  EXPECT_DOUBLE_EQ(c.yaw_rate_dps, -90) << "clamped";
  EXPECT_DOUBLE_EQ(c.vertical_mps, -1) << "clamped";
  EXPECT_DOUBLE_EQ(ToVelocityCommand(10, 2.5, 0.6, now, {}, -0.2).lateral_mps, -0.2) << "the engine's strafe";
}

TEST(VelocityLoop, HoversOnNumbersThatAreNotThere) {
  const VelocityCommand c = ToVelocityCommand(10, 2, 0.6, {0, std::nan(""), 2});
  EXPECT_EQ(c.forward_mps, 0);
  EXPECT_EQ(c.yaw_rate_dps, 0);
  EXPECT_EQ(ToVelocityCommand(std::nan(""), 2, 0.6, {0, 0, 2}).forward_mps, 0);
  const VelocityCommand sideways = ToVelocityCommand(10, 2, 0.6, {0, 0, 2}, {}, std::nan(""));
  EXPECT_TRUE(sideways.forward_mps == 0 && sideways.lateral_mps == 0);
  VelocityGains gains;
  gains.max_climb_mps = 0;
  EXPECT_FALSE(gains.Check().ok());
}

}  // namespace
}  // namespace retrace

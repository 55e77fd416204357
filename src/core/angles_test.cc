#include "retrace/core/angles.h"

#include <gtest/gtest.h>

namespace retrace {
namespace {

TEST(Angles, WrapAndDifferOnTheCircle) {
  EXPECT_DOUBLE_EQ(WrapDegrees360(-10), 350);
  EXPECT_DOUBLE_EQ(WrapDegrees360(720), 0);
  EXPECT_DOUBLE_EQ(AngleDifferenceDegrees(10, 350), 20);
  EXPECT_DOUBLE_EQ(AngleDifferenceDegrees(350, 10), -20);
  EXPECT_DOUBLE_EQ(AngleDifferenceDegrees(180, 0), 180) << "the half-open range (-180, 180]";
  EXPECT_NEAR(CircularMeanDegrees(350, 10), 0, 1e-12);
}

}  // namespace
}  // namespace retrace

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

TEST(Angles, BodyAxesTurnIntoEastAndNorthAndBack) {
  double east = 0, north = 0;
  BodyToEastNorth(90, 1, 0.5, &east, &north);  // facing east: right is south
  EXPECT_NEAR(east, 1, 1e-12);
  EXPECT_NEAR(north, -0.5, 1e-12);
  BodyToEastNorth(0, 1, 0.5, &east, &north);  // facing north: right is east
  EXPECT_NEAR(east, 0.5, 1e-12);
  EXPECT_NEAR(north, 1, 1e-12);
  double ahead = 0, right = 0;
  BodyToEastNorth(217, 0.3, -1.2, &east, &north);
  EastNorthToBody(217, east, north, &ahead, &right);
  EXPECT_NEAR(ahead, 0.3, 1e-12);
  EXPECT_NEAR(right, -1.2, 1e-12);
}

}  // namespace
}  // namespace retrace

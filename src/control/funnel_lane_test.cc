#include "retrace/control/funnel_lane.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "src/testing/synthetic_route.h"

namespace retrace {
namespace {

using testing::CameraPose;

// The destination keyframe E is taken at z = 10 m on the lane's axis; the
// vehicle is 2 m before it, offset laterally and vertically (Fig. 17).
class NineRegions : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = testing::MakeCorridorScene(2000, 15, 6, 14, 70, 8);
    noise_.pixel_sigma = 0;
    noise_.clutter = 0;
    noise_.flipped_bits = 0;
    destination_ = Render({0, 0, 10, 0});
  }
  testing::SyntheticView Render(const CameraPose& pose) { return testing::RenderView(scene_, pose, noise_, random_); }
  // True correspondences: same landmark in both views.
  static std::vector<FilteredMatch> Correspondences(const testing::SyntheticView& current,
                                                    const testing::SyntheticView& destination) {
    std::vector<FilteredMatch> matches;
    for (std::size_t i = 0; i < current.landmark_of.size(); ++i) {
      for (std::size_t j = 0; j < destination.landmark_of.size(); ++j) {
        if (current.landmark_of[i] >= 0 && current.landmark_of[i] == destination.landmark_of[j]) {
          matches.push_back({static_cast<int>(i), static_cast<int>(j), 0});
        }
      }
    }
    return matches;
  }
  FunnelLaneCommand Command(const CameraPose& pose) {
    const testing::SyntheticView current = Render(pose);
    const auto matches = Correspondences(current, destination_);
    EXPECT_GT(matches.size(), 100u);
    // eta = 1: only the visual terms, so the test sees what the funnel lane says.
    FunnelLaneOptions options;
    options.eta1 = options.eta2 = 1;
    return FunnelLaneController(options).Compute(current.features, destination_.features, matches, 90.0, 2.0, 90.0,
                                                 2.0);
  }

  testing::SyntheticScene scene_;
  testing::ViewNoise noise_;
  std::mt19937_64 random_{3};
  testing::SyntheticView destination_;
};

TEST_F(NineRegions, CommandsPointBackIntoTheLane) {
  // x: -1 = left of the lane, +1 = right. y is down in the camera frame, so
  // y = -0.5 is 0.5 m above the lane.
  for (double x : {-1.0, 0.0, 1.0}) {
    for (double y : {-0.5, 0.0, 0.5}) {
      const FunnelLaneCommand c = Command({x, y, 8, 0});
      ASSERT_TRUE(c.status.ok()) << c.status.ToString();
      const std::string where = "x " + std::to_string(x) + " y " + std::to_string(y);
      if (x < 0) {
        EXPECT_GT(c.visual_heading_correction_deg, 0.05) << where << ": turn right";
      } else if (x > 0) {
        EXPECT_LT(c.visual_heading_correction_deg, -0.05) << where << ": turn left";
      } else {
        EXPECT_EQ(c.heading_votes, 0) << where;
        EXPECT_DOUBLE_EQ(c.visual_heading_correction_deg, 0.0) << where;
      }
      if (y < 0) {
        EXPECT_LT(c.visual_height_correction_m, -0.005) << where << ": descend";
      } else if (y > 0) {
        EXPECT_GT(c.visual_height_correction_m, 0.005) << where << ": climb";
      } else {
        EXPECT_EQ(c.height_votes, 0) << where;
        EXPECT_DOUBLE_EQ(c.visual_height_correction_m, 0.0) << where;
      }
    }
  }
}

TEST_F(NineRegions, ATurnedVehicleIsTurnedBack) {
  // Definition 2: the lane rotates with the heading difference. Facing 10
  // degrees left of the destination's heading, the features sit further
  // right and ask to turn right; facing right, the reverse.
  EXPECT_GT(Command({0, 0, 8, -10 * 3.14159265 / 180}).visual_heading_correction_deg, 0.5);
  EXPECT_LT(Command({0, 0, 8, 10 * 3.14159265 / 180}).visual_heading_correction_deg, -0.5);
}

TEST(FunnelLaneTerms, AreEq12And13) {
  EXPECT_DOUBLE_EQ(FunnelSignedDistance(30, 10), 20 / std::sqrt(2.0));
  // Right of centre and further right than at E: gamma x min(u_C, f).
  EXPECT_DOUBLE_EQ(FunnelFeatureTerm(30, 10, 0.5), 0.5 * (20 / std::sqrt(2.0)));
  EXPECT_DOUBLE_EQ(FunnelFeatureTerm(5, -100, 1.0), 5.0);  // min picks u_C
  // Left and further left: gamma x max(u_C, f).
  EXPECT_DOUBLE_EQ(FunnelFeatureTerm(-30, -10, 0.5), 0.5 * (-20 / std::sqrt(2.0)));
  EXPECT_DOUBLE_EQ(FunnelFeatureTerm(-5, 100, 1.0), -5.0);
  // Inside the funnel: nothing.
  EXPECT_DOUBLE_EQ(FunnelFeatureTerm(10, 30, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(FunnelFeatureTerm(-10, -30, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(FunnelFeatureTerm(0, 5, 1.0), 0.0);
}

TEST(FunnelLaneController, BlendsWithTheTaughtHeadingAndHeight) {
  FeatureSet current, destination;
  current.image_width = destination.image_width = 641;
  current.image_height = destination.image_height = 481;  // centre (320, 240)
  Keypoint k;
  k.x = 320 + 40;
  k.y = 240;
  current.keypoints = {k};
  k.x = 320 + 20;
  destination.keypoints = {k};
  current.descriptors.resize(1);
  destination.descriptors.resize(1);
  const std::vector<FilteredMatch> one = {{0, 0, 0}};
  FunnelLaneOptions options;
  options.gamma1_deg_per_px = 0.1;
  options.gamma2_m_per_px = 0.01;
  const FunnelLaneController controller(options);
  const FunnelLaneCommand c = controller.Compute(current, destination, one, 350, 3.0, 10, 2.0);
  ASSERT_TRUE(c.status.ok());
  const double visual = 0.1 * 20 / std::sqrt(2.0);
  EXPECT_NEAR(c.visual_heading_correction_deg, visual, 1e-12);
  // Eq. 14 on the circle: 0.5 (350 + visual) + 0.5 x 10, i.e. near 0, not 180.
  EXPECT_NEAR(AngleDifferenceDegrees(c.desired_heading_deg, 0.0), 0.5 * visual, 1e-9);
  EXPECT_NEAR(c.desired_height_m, 0.5 * 3.0 + 0.5 * 2.0, 1e-12);  // Eq. 17, no vertical term

  // No features: only the sensor terms, the taught heading and height.
  const FunnelLaneCommand lost = controller.Compute(current, destination, {}, 200, 5.0, 10, 2.0);
  ASSERT_TRUE(lost.status.ok());
  EXPECT_NEAR(lost.desired_heading_deg, 10.0, 1e-9);
  EXPECT_NEAR(lost.desired_height_m, 2.0, 1e-12);
  EXPECT_EQ(lost.features, 0);
}

TEST(FunnelLaneController, DerivesGammasFromTheFieldOfView) {
  const FunnelLaneController controller;
  // 640x360: diagonal 734.3 px, 92 degrees.
  EXPECT_NEAR(controller.Gamma1(640, 360), 92.0 / std::hypot(640.0, 360.0), 1e-12);
  EXPECT_NEAR(controller.Gamma2(640, 360), 5 * std::tan(controller.Gamma1(640, 360) * M_PI / 180), 1e-12);
}

TEST(FunnelLaneController, RejectsBadInput) {
  FeatureSet f;
  f.image_width = 640;
  f.image_height = 480;
  const FunnelLaneController controller;
  EXPECT_NE(controller.Compute(f, f, {}, std::nan(""), 1, 0, 1).status.message().find("finite"), std::string::npos);
  const std::vector<FilteredMatch> bad = {{3, 0, 0}};
  EXPECT_FALSE(controller.Compute(f, f, bad, 0, 1, 0, 1).status.ok());
  FunnelLaneOptions o;
  o.eta1 = 1.5;
  EXPECT_NE(o.Check().message().find("eta1"), std::string::npos);
}

}  // namespace
}  // namespace retrace

#include "retrace/control/lateral_offset.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace retrace {
namespace {

// A level pinhole camera (640x360, f = 400 px) at height h over flat
// ground, seeing ground points and some far ones (trees, hills: above the
// centre row). The keyframe is at the origin facing +Z; the current camera
// is `right` metres to its right, `behind` metres short of it and turned
// `yaw_deg` to the right.
struct Scene {
  FeatureSet keyframe, current;
  std::vector<FilteredMatch> matches;
};

Scene View(double right, double behind, double yaw_deg, double h, int ground_points, std::uint64_t seed) {
  constexpr double f = 400, cx = 319.5, cy = 179.5;
  Scene scene;
  scene.keyframe.image_width = scene.current.image_width = 640;
  scene.keyframe.image_height = scene.current.image_height = 360;
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> across(-12, 12), along(3, 30), up(1, 15);
  const double psi = yaw_deg * M_PI / 180;
  auto project = [&](double x, double y_up, double z, double cam_x, double cam_z, double cam_yaw, float* u, float* v) {
    const double dx = x - cam_x, dz = z - cam_z;
    const double xc = std::cos(cam_yaw) * dx - std::sin(cam_yaw) * dz;  // right
    const double zc = std::sin(cam_yaw) * dx + std::cos(cam_yaw) * dz;  // forward
    *u = static_cast<float>(cx + f * xc / zc);
    *v = static_cast<float>(cy + f * (h - y_up) / zc);
    return zc > 0.5 && *u >= 0 && *u < 640 && *v >= 0 && *v < 360;
  };
  int placed = 0;
  for (int i = 0; i < 4 * ground_points + 60 && placed < ground_points + 30; ++i) {
    const bool ground = placed < ground_points;
    const double x = across(random), z = ground ? along(random) : 40 + along(random) * 3, y = ground ? 0 : up(random);
    Keypoint k, c;
    if (!project(x, y, z, 0, 0, 0, &k.x, &k.y) || !project(x, y, z, right, -behind, psi, &c.x, &c.y)) continue;
    scene.matches.push_back(
        {static_cast<int>(scene.current.keypoints.size()), static_cast<int>(scene.keyframe.keypoints.size()), 0});
    scene.keyframe.keypoints.push_back(k);
    scene.current.keypoints.push_back(c);
    ++placed;
  }
  return scene;
}

LateralOffsetOptions On() {
  LateralOffsetOptions options;
  options.enabled = true;
  options.cue = LateralCue::kGroundPlane;
  return options;
}

TEST(LateralOffset, ReadsTheOffsetWhateverTheHeadingAndTheDistanceToGo) {
  for (double right : {-1.5, -0.5, 0.0, 0.4, 1.2}) {
    for (double behind : {0.0, 1.5}) {
      for (double yaw : {-8.0, 0.0, 5.0}) {
        const Scene s = View(right, behind, yaw, 2.5, 60, 7);
        const LateralOffsetEstimate e = EstimateLateralOffset(s.current, s.keyframe, s.matches, 2.5, 400, On());
        ASSERT_TRUE(e.valid) << right << " " << behind << " " << yaw;
        EXPECT_NEAR(e.offset_m, right, 0.02) << "behind " << behind << ", yaw " << yaw;
        EXPECT_NEAR(e.short_m, behind, 0.02);
        EXPECT_NEAR(e.heading_deg, yaw, 0.05);
        EXPECT_GE(e.points, 50);
      }
    }
  }
}

TEST(LateralOffset, LeavesOutMismatchesAndNeedsGroundPoints) {
  Scene s = View(0.8, 1.0, 3, 3.0, 60, 11);
  // Keypoint noise of up to a pixel, and ten wrong matches: points sent far
  // across the image.
  std::mt19937_64 random(5);
  std::uniform_real_distribution<float> pixel(-1, 1);
  for (Keypoint& k : s.current.keypoints) k.x += pixel(random);
  for (int i = 0; i < 10; ++i) s.current.keypoints[static_cast<std::size_t>(i)].x += 150.0f * (i % 2 ? 1 : -1);
  const LateralOffsetEstimate e = EstimateLateralOffset(s.current, s.keyframe, s.matches, 3.0, 400, On());
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.refusal, LateralRefusal::kNone);
  EXPECT_NEAR(e.offset_m, 0.8, 0.15);
  EXPECT_LE(e.points, 52);
  const Scene sky = View(0.8, 0, 0, 3.0, 0, 3);  // far points only
  const LateralOffsetEstimate far = EstimateLateralOffset(sky.current, sky.keyframe, sky.matches, 3.0, 400, On());
  EXPECT_FALSE(far.valid);
  EXPECT_EQ(far.refusal, LateralRefusal::kFewMatches) << "no ground points";
  const LateralOffsetEstimate flat = EstimateLateralOffset(s.current, s.keyframe, s.matches, 0.0, 400, On());
  EXPECT_FALSE(flat.valid) << "no height, no depth";
  EXPECT_EQ(flat.refusal, LateralRefusal::kNotJudged);
  LateralOffsetOptions off = On();
  off.enabled = false;
  EXPECT_FALSE(EstimateLateralOffset(s.current, s.keyframe, s.matches, 3.0, 400, off).valid) << "off";
  EXPECT_STREQ(LateralRefusalName(LateralRefusal::kFewNearPoints), "few-near-points");
}

TEST(LateralOffset, SteersBackWithinItsLimit) {
  LateralOffsetOptions options = On();
  LateralOffsetEstimate e;
  e.valid = true;
  e.offset_m = 0.4;  // right of the path: move left
  EXPECT_DOUBLE_EQ(LateralSpeed(e, options), -0.2);
  e.offset_m = -3;
  EXPECT_DOUBLE_EQ(LateralSpeed(e, options), options.max_speed_mps);
  e.valid = false;
  EXPECT_EQ(LateralSpeed(e, options), 0);
  options.enabled = false;
  e.valid = true;
  EXPECT_EQ(LateralSpeed(e, options), 0);
  LateralOffsetOptions bad;
  bad.min_points = 2;
  EXPECT_FALSE(bad.Check().ok());
}

LateralOffsetOptions ByEpipole() {
  const LateralOffsetOptions options;
  EXPECT_TRUE(options.enabled && options.cue == LateralCue::kEpipole) << "the default";
  return options;
}

TEST(LateralOffsetByEpipole, ReadsTheDirectionToTheKeyframeWhateverTheHeading) {
  for (double right : {-0.7, -0.3, 0.0, 0.5}) {
    for (double behind : {1.5, 3.0}) {
      for (double yaw : {-6.0, 0.0, 4.0}) {
        const Scene s = View(right, behind, yaw, 2.0, 60, 13);
        const LateralOffsetEstimate e = EstimateOffsetByEpipole(s.current, s.keyframe, s.matches, 400, ByEpipole());
        ASSERT_TRUE(e.valid) << right << " " << behind << " " << yaw << ": near points " << e.parallax_points;
        EXPECT_EQ(e.cue, LateralCue::kEpipole) << "its figure is a ratio, never metres";
        EXPECT_EQ(e.offset_m, 0);
        EXPECT_NEAR(e.offset_ratio, right / behind, 0.02) << "behind " << behind << ", yaw " << yaw;
        EXPECT_NEAR(e.heading_deg, yaw, 0.2);
        EXPECT_EQ(e.points, static_cast<int>(s.matches.size()));
      }
    }
  }
}

TEST(LateralOffsetByEpipole, LeavesOutMismatchesAndRefusesWhatItCannotSee) {
  Scene s = View(0.6, 2.0, 3, 2.0, 60, 17);
  std::mt19937_64 random(5);
  std::uniform_real_distribution<float> pixel(-0.5, 0.5);
  for (Keypoint& k : s.current.keypoints) {
    k.x += pixel(random);
    k.y += pixel(random);
  }
  for (int i = 0; i < 10; ++i) s.current.keypoints[static_cast<std::size_t>(i)].x += 150.0f * (i % 2 ? 1 : -1);
  const LateralOffsetEstimate e = EstimateOffsetByEpipole(s.current, s.keyframe, s.matches, 400, ByEpipole());
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.refusal, LateralRefusal::kNone);
  EXPECT_NEAR(e.offset_ratio, 0.3, 0.06);
  EXPECT_LE(e.points, 80) << "the wrong matches are not inliers";
  // Turned on the spot: only rotation, no direction to read.
  const Scene turned = View(0, 0, 8, 2.0, 60, 19);
  const LateralOffsetEstimate spot =
      EstimateOffsetByEpipole(turned.current, turned.keyframe, turned.matches, 400, ByEpipole());
  EXPECT_FALSE(spot.valid);
  EXPECT_EQ(spot.parallax_points, 0);
  EXPECT_EQ(spot.refusal, LateralRefusal::kFewNearPoints);
  const Scene past = View(0.3, -1.5, 0, 2.0, 60, 23);  // the keyframe is behind
  const LateralOffsetEstimate behind =
      EstimateOffsetByEpipole(past.current, past.keyframe, past.matches, 400, ByEpipole());
  EXPECT_FALSE(behind.valid);
  EXPECT_EQ(behind.refusal, LateralRefusal::kKeyframeBehind);
  const Scene aside = View(2.0, 0.5, 0, 2.0, 60, 29);  // 76 degrees aside: beyond max_offset_ratio
  const LateralOffsetEstimate wide =
      EstimateOffsetByEpipole(aside.current, aside.keyframe, aside.matches, 400, ByEpipole());
  EXPECT_FALSE(wide.valid);
  EXPECT_EQ(wide.refusal, LateralRefusal::kBeyondLargest);
  const LateralOffsetEstimate none = EstimateOffsetByEpipole(s.current, s.keyframe, {}, 400, ByEpipole());
  EXPECT_FALSE(none.valid) << "no matches";
  EXPECT_EQ(none.refusal, LateralRefusal::kFewMatches);
  Scene degenerate = s;  // every point seen at one place, then on one line
  for (Keypoint& k : degenerate.current.keypoints) k.x = k.y = 100;
  const LateralOffsetEstimate one_place =
      EstimateOffsetByEpipole(degenerate.current, degenerate.keyframe, degenerate.matches, 400, ByEpipole());
  EXPECT_FALSE(one_place.valid);
  EXPECT_NE(one_place.refusal, LateralRefusal::kNone);
  for (std::size_t i = 0; i < degenerate.current.keypoints.size(); ++i) {
    degenerate.current.keypoints[i].x = static_cast<float>(i);
    degenerate.current.keypoints[i].y = 50;
  }
  EXPECT_FALSE(
      EstimateOffsetByEpipole(degenerate.current, degenerate.keyframe, degenerate.matches, 400, ByEpipole()).valid);
}

// Most matches wrong (a changed light): a bounded RANSAC either finds the
// direction or says it has none, never a chance model's.
TEST(LateralOffsetByEpipole, FindsTheDirectionAmongWrongMatchesOrRefusesIt) {
  for (int right_percent : {100, 60, 45, 20, 10}) {
    Scene s = View(0.5, 2.0, 2, 2.0, 120, 31);
    std::mt19937_64 random(right_percent);
    std::uniform_real_distribution<float> u(0, 639), v(0, 359);
    std::uniform_int_distribution<int> percent(0, 99);
    int right = 0;
    for (Keypoint& k : s.current.keypoints) {
      if (percent(random) < right_percent) {
        ++right;
      } else {
        k.x = u(random);
        k.y = v(random);
      }
    }
    const LateralOffsetEstimate e = EstimateOffsetByEpipole(s.current, s.keyframe, s.matches, 400, ByEpipole());
    const double share = static_cast<double>(right) / static_cast<double>(s.matches.size());
    if (share >= 0.4) {
      ASSERT_TRUE(e.valid) << right_percent << " % right: " << e.points << " inliers";
    }
    if (e.valid) {
      EXPECT_NEAR(e.offset_ratio, 0.25, 0.04) << right_percent << " % right";
    }
    if (share < 0.25) {
      EXPECT_FALSE(e.valid) << right_percent << " % right: a chance model, d / a " << e.offset_ratio;
    }
  }
  LateralOffsetOptions bad = ByEpipole();
  bad.epipole_max_draws = 0;
  EXPECT_FALSE(bad.Check().ok());
  bad = ByEpipole();
  bad.epipole_min_inlier_share = 1.5;
  EXPECT_FALSE(bad.Check().ok());
}

TEST(LateralOffsetByEpipole, StrafesAShareOfTheForwardSpeed) {
  const LateralOffsetOptions options = ByEpipole();
  LateralOffsetEstimate e;
  e.valid = true;
  e.cue = LateralCue::kEpipole;
  e.offset_ratio = 0.25;  // right of the path
  EXPECT_DOUBLE_EQ(LateralSpeed(e, options, 0.6), -options.epipole_gain * 0.6 * 0.25);
  EXPECT_EQ(LateralSpeed(e, options, 0.0), 0) << "stopped to turn: no strafing";
  e.offset_ratio = -0.6;
  EXPECT_DOUBLE_EQ(LateralSpeed(e, options, 1.0), options.max_speed_mps);
  LateralOffsetOptions bad = ByEpipole();
  bad.epipole_ransac_px = 0;
  EXPECT_FALSE(bad.Check().ok());
  bad = ByEpipole();
  bad.cue = static_cast<LateralCue>(7);
  EXPECT_FALSE(bad.Check().ok());
}

}  // namespace
}  // namespace retrace

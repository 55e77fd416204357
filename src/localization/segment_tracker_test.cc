#include "retrace/localization/segment_tracker.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "src/testing/synthetic_route.h"

namespace retrace {
namespace {

using testing::CameraPose;
using testing::RenderView;

// Keyframes every 2 m along a straight corridor: segment k lies between
// z = 2k and z = 2k + 2 (10 segments).
class TrackedRoute : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = testing::MakeCorridorScene(3000, 12, 5, 4, 90, 1);
    for (int k = 0; k <= 10; ++k) ASSERT_TRUE(keyframes_.Add(View(2.0 * k)).ok());
  }
  FeatureSet View(double z) { return RenderView(scene_, CameraPose{0, 0, z, 0}, noise_, random_).features; }

  testing::SyntheticScene scene_;
  testing::ViewNoise noise_;
  std::mt19937_64 random_{3};
  KeyframeSet keyframes_;
};

TEST_F(TrackedRoute, FollowsTheVehicleThroughAWindowAndSteersByTheChosenSegment) {
  SegmentTracker tracker(&keyframes_, nullptr);
  ASSERT_TRUE(tracker.Start(0).ok());
  int segment = 0, frames = 0, steered = 0;
  for (double z = 0.5; z < 19.5; z += 0.5, ++frames) {
    const TrackedSegment t = tracker.Track(View(z), segment, false);
    ASSERT_TRUE(t.status.ok()) << t.status.ToString();
    EXPECT_FALSE(t.global);
    EXPECT_LE(t.localization.candidates.size(), 3u) << "a window of radius 1";
    ASSERT_GE(t.segment, 0);
    EXPECT_NEAR(t.segment, static_cast<int>(z / 2), 1) << "z = " << z;
    EXPECT_EQ(t.evidence.segment, t.segment) << "the evidence is the chosen segment's";
    steered += t.localization.end_matches.empty() ? 0 : 1;
    segment = t.segment;
  }
  EXPECT_GE(segment, 8);
  EXPECT_GE(steered, frames * 9 / 10) << "the chosen segment's end matches come back to steer by";
}

TEST_F(TrackedRoute, AnUnknownStartIsFoundOverTheWholeRoute) {
  SegmentTracker tracker(&keyframes_, nullptr);
  ASSERT_TRUE(tracker.Start(std::nullopt).ok());
  const TrackedSegment t = tracker.Track(View(13), -1, false);
  ASSERT_TRUE(t.status.ok());
  EXPECT_TRUE(t.global);
  EXPECT_EQ(t.localization.candidates.size(), 10u);
  EXPECT_EQ(t.segment, 6);
}

TEST_F(TrackedRoute, MovesBackOnlyAfterSeveralFramesAgree) {
  SegmentTrackerOptions options;
  options.sequential = false;  // the localizer alone, so only the hysteresis holds the estimate
  SegmentTracker tracker(&keyframes_, nullptr, options);
  ASSERT_TRUE(tracker.Start(5).ok());
  // The vehicle is really in segment 4 (a setback): the first two frames
  // keep 5, the third moves back.
  for (int frame = 0; frame < 3; ++frame) {
    const TrackedSegment t = tracker.Track(View(9), 5, false);
    ASSERT_TRUE(t.status.ok());
    EXPECT_EQ(t.localization.best_segment, 4);
    EXPECT_EQ(t.segment, frame < 2 ? 5 : 4) << "frame " << frame;
    EXPECT_EQ(t.evidence.segment, t.segment);
  }
  options.backtrack_frames = 0;
  EXPECT_NE(options.Check().message().find("backtrack_frames"), std::string::npos);
  options.backtrack_frames = 3;
  options.backtrack_margin = std::nan("");
  EXPECT_NE(options.Check().message().find("backtrack_margin"), std::string::npos);
}

TEST_F(TrackedRoute, WithTheFilterTooAStepBackNeedsSeveralFrames) {
  // The end keyframe of segment 4 was reached, so the caller moved on to 5,
  // but the views are still segment 4's: once the filter's belief is back
  // in 4, the estimate follows on the third frame, not at once.
  SegmentTracker tracker(&keyframes_, nullptr);
  ASSERT_TRUE(tracker.SetSegmentDurations(std::vector<double>(10, 2.0)).ok());
  ASSERT_TRUE(tracker.Start(4).ok());
  tracker.MoveTo(5);
  int segment = 5, believed_back = -1;
  std::vector<int> estimates;
  for (int frame = 0; frame < 12; ++frame) {
    const TrackedSegment t = tracker.Track(View(9), segment, false, 0.05);
    ASSERT_TRUE(t.status.ok());
    if (believed_back < 0 && tracker.believed_segment() == 4) believed_back = frame;
    estimates.push_back(t.segment);
    segment = t.segment;
  }
  ASSERT_GE(believed_back, 0) << "the belief never went back";
  ASSERT_LT(believed_back + 2, 12);
  EXPECT_EQ(estimates[believed_back], 5);
  EXPECT_EQ(estimates[believed_back + 1], 5);
  EXPECT_EQ(estimates[believed_back + 2], 4);
}

TEST_F(TrackedRoute, ALostStretchIsFlownOnTheTeachClock) {
  // Taught at 1 m/s: 2 s per segment. The vehicle flies a segment per
  // frame through four frames that show nothing (the caller keeps its last
  // segment, 1), then sees segment 5 again.
  const auto track_after_gap = [&](MotionPrior prior) {
    SegmentTrackerOptions options;
    options.motion_prior = prior;
    SegmentTracker tracker(&keyframes_, nullptr, options);
    EXPECT_TRUE(tracker.SetSegmentDurations(std::vector<double>(10, 2.0)).ok());
    EXPECT_TRUE(tracker.Start(1).ok());
    // Another place altogether: its features match none of the route's.
    const testing::SyntheticScene elsewhere = testing::MakeCorridorScene(3000, 12, 5, 4, 90, 77);
    for (int frame = 0; frame < 4; ++frame) {
      const FeatureSet nothing = RenderView(elsewhere, CameraPose{0, 0, 1.0 + frame, 0}, noise_, random_).features;
      EXPECT_TRUE(tracker.Track(nothing, 1, false, 2.0).status.ok());
    }
    return tracker.Track(View(11), 1, false, 2.0);
  };
  const TrackedSegment timed = track_after_gap(MotionPrior::kTeachClock);
  ASSERT_TRUE(timed.status.ok()) << timed.status.ToString();
  EXPECT_EQ(timed.segment, 5) << "the window followed the belief along the route";
  const TrackedSegment fixed = track_after_gap(MotionPrior::kFixed);
  EXPECT_LT(fixed.segment, 4) << "the fixed split, tuned for 20 Hz, falls behind a segment per frame";
}

// The window follows the belief's peak only so far in a frame: a frame
// that claims 10 s of the teacher's time (five segments' worth) moves a
// window bounded at 2 segments by no more than 2, and an unbounded one
// further. (The bound is there for a belief flattened by few matches,
// whose peak can be anywhere.)
TEST_F(TrackedRoute, TheWindowMovesAtMostItsShiftInAFrame) {
  const auto centre_after_jump = [&](int max_shift) {
    SegmentTrackerOptions options;
    options.max_window_shift = max_shift;
    options.sequential_options.stay = 0.01;  // the teach clock's move, nothing of the fixed split
    SegmentTracker tracker(&keyframes_, nullptr, options);
    EXPECT_TRUE(tracker.SetSegmentDurations(std::vector<double>(10, 2.0)).ok());
    EXPECT_TRUE(tracker.Start(1).ok());
    const testing::SyntheticScene elsewhere = testing::MakeCorridorScene(3000, 12, 5, 4, 90, 77);
    std::mt19937_64 random(5);  // the same frame for both
    const FeatureSet nothing = RenderView(elsewhere, CameraPose{0, 0, 1.0, 0}, noise_, random).features;
    EXPECT_TRUE(tracker.Track(nothing, 1, false, 10.0).status.ok());
    const TrackedSegment t = tracker.Track(nothing, 1, false, 0.0);
    EXPECT_TRUE(t.status.ok()) << t.status.ToString();
    const std::vector<int>& c = t.localization.candidates;
    return c.empty() ? -1 : (c.front() + c.back()) / 2;
  };
  const int bounded = centre_after_jump(2), unbounded = centre_after_jump(0);
  EXPECT_GE(bounded, 1);
  EXPECT_LE(bounded, 3) << "at most two segments on from 1, where the window was";
  EXPECT_GT(unbounded, 3) << "unbounded: where the belief went";
  SegmentTrackerOptions bad;
  bad.max_window_shift = -1;
  EXPECT_NE(bad.Check().message().find("max_window_shift"), std::string::npos);
}

// A descent taught on the spot: keyframes 2, 3 and 4 show the same view
// (z = 4) from 3, 2.25 and 1.5 m. Segments 2 and 3 look alike; only the
// altimeter tells them apart.
TEST_F(TrackedRoute, TheAltimeterTellsApartSegmentsThatDifferInHeightOnly) {
  KeyframeSet descent;
  for (double z : {0.0, 2.0, 4.0, 4.0, 4.0, 6.0, 8.0}) ASSERT_TRUE(descent.Add(View(z)).ok());
  const std::vector<double> heights = {3.0, 3.0, 3.0, 2.25, 1.5, 1.5, 1.5};
  const FeatureSet query = View(4.0);
  const auto global_at = [&](double height_m, double sigma_m) {
    SegmentTrackerOptions options;
    options.height_sigma_m = sigma_m;
    SegmentTracker tracker(&descent, nullptr, options);
    EXPECT_TRUE(tracker.SetKeyframeHeights(heights).ok());
    EXPECT_TRUE(tracker.Start(std::nullopt).ok());
    const TrackedSegment t = tracker.Track(query, -1, true, -1, height_m);
    EXPECT_TRUE(t.status.ok()) << t.status.ToString();
    return t;
  };
  const TrackedSegment above = global_at(3.0, 0.5);
  const TrackedSegment below = global_at(1.5, 0.5);
  EXPECT_TRUE(above.segment == 1 || above.segment == 2) << "before the descent, got " << above.segment;
  EXPECT_TRUE(below.segment == 3 || below.segment == 4) << "after the descent, got " << below.segment;
  EXPECT_EQ(above.localization.scores, below.localization.scores) << "the reported scores stay appearance alone";
  // Off, or with no altitude, the two are one answer.
  EXPECT_EQ(global_at(3.0, 0).segment, global_at(1.5, 0).segment);
  EXPECT_EQ(global_at(std::nan(""), 0.5).segment, global_at(1.5, 0).segment);

  SegmentTracker tracker(&descent, nullptr);
  EXPECT_NE(tracker.SetKeyframeHeights({1, 2}).message().find("2 heights for 7 keyframes"), std::string::npos);
  SegmentTrackerOptions bad;
  bad.height_floor = 0;
  EXPECT_NE(bad.Check().message().find("height_floor"), std::string::npos);
  bad = {};
  bad.height_sigma_m = std::nan("");
  EXPECT_NE(bad.Check().message().find("height_sigma_m"), std::string::npos);
  bad = {};
  bad.height_tolerance_m = -0.1;
  EXPECT_NE(bad.Check().message().find("height_tolerance_m"), std::string::npos);
  bad.height_tolerance_m = std::numeric_limits<double>::infinity();
  EXPECT_NE(bad.Check().message().find("height_tolerance_m"), std::string::npos);
}

// A place passed twice at different headings, as a route that crosses
// itself: segments 1 and 5 show the same views, taught facing north
// (turning from 350 through 0 to 20 degrees) and south (170 to 200). The
// compass tells them apart; appearance alone cannot.
TEST_F(TrackedRoute, TheCompassTellsApartTwoPassesOfOnePlace) {
  KeyframeSet crossing;
  for (double z : {0.0, 2.0, 4.0, 6.0, 8.0, 2.0, 4.0, 10.0}) ASSERT_TRUE(crossing.Add(View(z)).ok());
  const std::vector<double> headings = {350, 350, 20, 90, 90, 170, 200, 270};
  const FeatureSet query = View(3.0);
  const auto global_at = [&](double heading_deg, double gate_deg) {
    SegmentTrackerOptions options;
    options.heading_gate_deg = gate_deg;
    SegmentTracker tracker(&crossing, nullptr, options);
    EXPECT_TRUE(tracker.SetKeyframeHeadings(headings).ok());
    EXPECT_TRUE(tracker.Start(std::nullopt).ok());
    const TrackedSegment t = tracker.Track(query, -1, true, -1, std::nan(""), heading_deg);
    EXPECT_TRUE(t.status.ok()) << t.status.ToString();
    return t;
  };
  const int off = global_at(5, 0).segment;
  ASSERT_TRUE(off == 1 || off == 5) << "appearance alone should find one of the two passes, got " << off;
  EXPECT_EQ(global_at(185, 0).segment, off) << "off, the compass changes nothing";
  EXPECT_EQ(global_at(5, 90).segment, 1) << "facing north, within the arc 350 -> 20";
  EXPECT_EQ(global_at(185, 90).segment, 5) << "facing south";
  EXPECT_EQ(global_at(100, 90).segment, off) << "within 90 degrees of both: appearance decides";
  EXPECT_EQ(global_at(std::nan(""), 90).segment, off) << "no compass: appearance decides";
  EXPECT_EQ(global_at(5, 90).localization.scores, global_at(185, 90).localization.scores)
      << "the reported scores stay appearance alone";

  SegmentTracker tracker(&crossing, nullptr);
  EXPECT_NE(tracker.SetKeyframeHeadings({1, 2}).message().find("2 headings for 8 keyframes"), std::string::npos);
  SegmentTrackerOptions bad;
  bad.heading_gate_deg = 181;
  EXPECT_NE(bad.Check().message().find("heading_gate_deg"), std::string::npos);
  bad = {};
  bad.heading_floor = 0;
  EXPECT_NE(bad.Check().message().find("heading_floor"), std::string::npos);
}

// While tracking, a move to a segment taught facing away from the compass
// is refused outright: segments 0-4 of the corridor were taught facing
// north, segment 5 turning to 170 degrees, the rest facing 170.
TEST_F(TrackedRoute, TheCompassRefusesAMoveToASegmentFacingAway) {
  std::vector<double> headings(11, 170.0);
  for (int k = 0; k <= 5; ++k) headings[k] = 0;
  const auto moves_to = [&](double heading_deg, double gate_deg) {
    SegmentTrackerOptions options;
    options.heading_gate_deg = gate_deg;
    SegmentTracker tracker(&keyframes_, nullptr, options);
    EXPECT_TRUE(tracker.SetKeyframeHeadings(headings).ok());
    EXPECT_TRUE(tracker.Start(5).ok());
    const TrackedSegment t = tracker.Track(View(13.0), 5, false, -1, std::nan(""), heading_deg);
    EXPECT_TRUE(t.status.ok()) << t.status.ToString();
    return t.segment;
  };
  ASSERT_EQ(moves_to(0, 0), 6) << "the view is segment 6's";
  EXPECT_EQ(moves_to(170, 90), 6) << "facing the way segment 6 was taught";
  EXPECT_EQ(moves_to(0, 90), 5) << "facing north, as segment 5 (turning) was but 6 was not";
  EXPECT_EQ(moves_to(std::nan(""), 90), 6) << "no compass: appearance decides";
}

// A step back the altimeter refutes: the vehicle, tracked in segment 3
// (taught descending 2.25 -> 1.5 m) and at 1.5 m, sees what segment 2
// (3 -> 2.25 m) showed, as a view taught before a descent on the spot does.
TEST_F(TrackedRoute, TheAltimeterVetoesAStepBackOverADescent) {
  KeyframeSet descent;
  for (double z : {0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0}) ASSERT_TRUE(descent.Add(View(z)).ok());
  const std::vector<double> heights = {3.0, 3.0, 3.0, 2.25, 1.5, 1.5, 1.5};
  const auto lowest_over_frames = [&](bool veto, double height_m) {
    SegmentTrackerOptions options;
    options.height_vetoes_steps_back = veto;
    SegmentTracker tracker(&descent, nullptr, options);
    EXPECT_TRUE(tracker.SetKeyframeHeights(heights).ok());
    EXPECT_TRUE(tracker.Start(3).ok());
    int segment = 3, lowest = 3;
    for (int frame = 0; frame < 8; ++frame) {
      const TrackedSegment t = tracker.Track(View(4.6), segment, false, -1, height_m);
      EXPECT_TRUE(t.status.ok()) << t.status.ToString();
      segment = t.segment;
      lowest = std::min(lowest, segment);
    }
    return lowest;
  };
  ASSERT_LT(lowest_over_frames(false, 1.5), 3) << "appearance alone steps back over the finished descent";
  EXPECT_EQ(lowest_over_frames(true, 1.5), 3) << "1.5 m fits segment 3, not segment 2 (1.95-3.3 m)";
  EXPECT_LT(lowest_over_frames(true, 0.5), 3) << "an altimeter that fits neither segment vetoes nothing";
  EXPECT_LT(lowest_over_frames(true, std::nan("")), 3) << "nor does a missing altitude";
}

// The vehicle is in segment 3 but sees segment 2 (z 5.8 of 4-6), which
// scores 1.6-2.5 times as much. A step back needs its lead to exceed the
// margin in each of backtrack_frames frames.
TEST_F(TrackedRoute, AStepBackNeedsALeadBeyondTheMargin) {
  const auto steps_back = [&](double margin) {
    SegmentTrackerOptions options;
    options.backtrack_margin = margin;
    SegmentTracker tracker(&keyframes_, nullptr, options);
    EXPECT_TRUE(tracker.Start(3).ok());
    int back = 0;
    for (int frame = 0; frame < 20; ++frame) {
      const TrackedSegment t = tracker.Track(View(5.8), 3, false);
      EXPECT_TRUE(t.status.ok()) << t.status.ToString();
      back += t.segment < 3 ? 1 : 0;
    }
    return back;
  };
  EXPECT_GT(steps_back(0), 10) << "any lead counts";
  EXPECT_GT(steps_back(0.25), 10) << "a clear lead still wins";
  EXPECT_EQ(steps_back(3.0), 0) << "a lead within the margin never counts";
}

TEST_F(TrackedRoute, SegmentDurationsMustMatchTheRoute) {
  SegmentTracker tracker(&keyframes_, nullptr);
  EXPECT_NE(tracker.SetSegmentDurations({1, 2}).message().find("2 durations for 10 segments"), std::string::npos);
  // A clockless or crafted route's entries fall back to the fixed split.
  std::vector<double> crafted(10, std::nan(""));
  crafted[3] = -1;
  crafted[4] = 0;
  ASSERT_TRUE(tracker.SetSegmentDurations(crafted).ok());
  ASSERT_TRUE(tracker.Start(3).ok());
  const TrackedSegment t = tracker.Track(View(7), 3, false, 1e300);
  ASSERT_TRUE(t.status.ok());
  EXPECT_EQ(t.segment, 3);
}

}  // namespace
}  // namespace retrace

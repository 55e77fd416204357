#include "retrace/repeat/repeat_engine.h"
#include "retrace/route/teach_recorder.h"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "src/testing/synthetic_flight.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 40;

// Teaches a zoom flight into graf1.png once for all tests.
class Repeat : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new cv::Mat(testing::LoadOpenCvSample("graf1.png"));
    if (scene_->empty()) return;
    path_ = new std::string(
        (fs::temp_directory_path() / ("retrace_repeat_" + std::to_string(getpid()) + ".route")).string());
    fs::remove(*path_);
    TeachRecorder teach;
    ASSERT_TRUE(teach.Start(*path_, TeachOptions{}).ok());
    for (int i = 0; i < kFrames; ++i) {
      ASSERT_TRUE(teach.Offer(Frame(i), {0.05 * i, 90.0, 2.0}).status.ok());
    }
    ASSERT_TRUE(teach.Finish().ok());
  }
  static void TearDownTestSuite() {
    if (path_) fs::remove(*path_);
    delete path_;
    delete scene_;
  }
  void SetUp() override {
    if (scene_->empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
    ASSERT_TRUE(LoadEngine(engine_, SmallIndex()));
    ASSERT_GE(engine_.segment_count(), 2);
  }
  // The defaults, with a keyframe index small enough to train in a moment.
  static RepeatOptions SmallIndex() {
    RepeatOptions options;
    options.index.vocabulary_size = 512;
    options.index.training_descriptors = 5000;
    return options;
  }
  // `engine` loaded with the taught route and `options`.
  static ::testing::AssertionResult LoadEngine(RepeatEngine& engine, const RepeatOptions& options) {
    LoadedRoute route;
    Status status = LoadRoute(*path_, &route);
    if (status.ok()) status = engine.Load(std::move(route), options);
    if (status.ok()) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << status.ToString();
  }
  static cv::Mat Frame(int i, double dx = 0, double dy = 0) {
    return testing::FlightFrame(*scene_, i, {640, 480}, 0.02, dx, dy);
  }
  static inline cv::Mat* scene_ = nullptr;
  static inline std::string* path_ = nullptr;
  RepeatEngine engine_;
};

TEST_F(Repeat, FliesTheTaughtRouteToItsEnd) {
  ASSERT_TRUE(engine_.Start().ok());  // unknown start: global first
  int last_segment = -1;
  bool finished = false;
  for (int i = 0; i < kFrames + 10 && !finished; ++i) {
    const RepeatStep step = engine_.Step(Frame(std::min(i, kFrames - 1)), {0.05 * i, 90, 2});
    ASSERT_TRUE(step.status.ok()) << step.status.ToString();
    if (i == 0) {
      EXPECT_TRUE(step.relocalized);
    }
    ASSERT_NE(step.state, RepeatState::kLost) << "frame " << i;
    EXPECT_GE(step.segment, last_segment) << "went backwards at frame " << i;
    last_segment = step.segment;
    finished = step.state == RepeatState::kFinished;
    if (finished) {
      EXPECT_EQ(step.forward_speed_mps, 0);
    } else {
      EXPECT_GT(step.forward_speed_mps, 0);
    }
    EXPECT_GT(step.end_matches.after_ransac, 0);
  }
  EXPECT_TRUE(finished) << "never reached the end; last segment " << last_segment;
  EXPECT_EQ(last_segment, engine_.segment_count() - 1);
}

TEST_F(Repeat, AnOffsetFlightIsSteeredBack) {
  ASSERT_TRUE(engine_.Start(0).ok());
  // The camera sees 25 scene pixels right of and above the taught view, as
  // if it flew right of and above the route: the features sit left and
  // low, so the lane says turn left and descend.
  double heading = 0, height = 0;
  int tracked = 0;
  for (int i = 2; i < kFrames - 4; ++i) {
    const RepeatStep step = engine_.Step(Frame(i, 25, -25), {0.05 * i, 90, 2});
    ASSERT_TRUE(step.status.ok());
    if (step.state != RepeatState::kTracking) continue;
    heading += step.control.visual_heading_correction_deg;
    height += step.control.visual_height_correction_m;
    ++tracked;
  }
  ASSERT_GT(tracked, 10);
  EXPECT_LT(heading / tracked, -0.1) << "should turn left";
  EXPECT_LT(height / tracked, 0.0) << "should descend";
}

TEST_F(Repeat, LostFramesFlyTheTaughtHeadingThenRelocalize) {
  RepeatOptions options;
  ASSERT_TRUE(engine_.Start(1).ok());
  ASSERT_EQ(engine_.Step(Frame(8), {0, 90, 2}).state, RepeatState::kTracking);
  const cv::Mat blank(480, 640, CV_8U, cv::Scalar(128));
  RepeatStep step;
  int lost = 0;
  for (int i = 0; i < options.relocalize_after_lost_frames; ++i) {
    step = engine_.Step(blank, {0.1 * i, 45, 5});
    ASSERT_TRUE(step.status.ok());
    lost += step.state == RepeatState::kLost ? 1 : 0;
    // Only the sensor terms: the taught heading (90) and height (2).
    EXPECT_NEAR(step.desired_heading_deg, 90, 1e-9);
    EXPECT_NEAR(step.desired_height_m, 2, 1e-9);
    EXPECT_GT(step.forward_speed_mps, 0);
  }
  EXPECT_EQ(lost, options.relocalize_after_lost_frames - 1);
  EXPECT_EQ(step.state, RepeatState::kRelocalizing);
  step = engine_.Step(Frame(20), {1, 90, 2});
  EXPECT_TRUE(step.relocalized);
  EXPECT_EQ(step.state, RepeatState::kTracking);
}

// With every frame lost (a match threshold no frame reaches), the
// whole-image cue steers: the camera sees 40 scene px right of the taught
// view, the scene sits left in the frame, and the cue turns left, as the
// funnel lane does on the same frames (AnOffsetFlightIsSteeredBack).
TEST_F(Repeat, WhileLostTheWholeImageCueSteers) {
  RepeatOptions options = SmallIndex();
  options.min_matches = options.speed.confident_matches = 100000;
  RepeatEngine engine;
  ASSERT_TRUE(LoadEngine(engine, options));
  ASSERT_TRUE(engine.route().heading_cues.available()) << "the teach stores a cue per keyframe";
  for (const double dx : {40.0, -40.0}) {
    ASSERT_TRUE(engine.Start(1).ok());
    const RepeatStep step = engine.Step(Frame(8, dx, 0), {0, 90, 2});
    ASSERT_TRUE(step.status.ok()) << step.status.ToString();
    ASSERT_EQ(step.state, RepeatState::kLost);
    ASSERT_TRUE(step.heading_cue.status.ok()) << step.heading_cue.status.ToString();
    EXPECT_EQ(step.heading_cue.keyframe, 2) << "the end keyframe of segment 1";
    ASSERT_TRUE(step.heading_cue.confident) << "score " << step.heading_cue.score;
    EXPECT_EQ(step.heading_source, HeadingSource::kImageCue);
    // Half the cue's correction (eta1 = 0.5) from heading 90 = psi_0.
    EXPECT_GT(std::abs(step.heading_cue.correction_deg), 1.0);
    EXPECT_LT(std::abs(step.heading_cue.correction_deg), 10.0);
    EXPECT_EQ(step.heading_cue.correction_deg<0, dx> 0) << "dx " << dx;
    EXPECT_NEAR(step.desired_heading_deg, 90 + 0.5 * step.heading_cue.correction_deg, 1e-9);
  }
  // A view the cue cannot place leaves psi_0 alone.
  ASSERT_TRUE(engine.Start(1).ok());
  const RepeatStep blank = engine.Step(testing::BlurredNoise(640, 480, 99, 3.0), {0, 45, 2});
  EXPECT_FALSE(blank.heading_cue.confident) << "score " << blank.heading_cue.score;
  EXPECT_EQ(blank.heading_source, HeadingSource::kSensors);
  EXPECT_NEAR(blank.desired_heading_deg, 90, 1e-9);
}

// The frame's cue is made in the step the first time (a tracking engine
// does not expect to read it), and aside while the features are extracted
// once lost; on a second thread or not, it reads the same.
TEST_F(Repeat, TheFramesCueReadsTheSameMadeInTheStepOrAside) {
  std::vector<HeadingCueReading> readings;
  for (const bool parallel : {true, false}) {
    RepeatOptions options = SmallIndex();
    options.min_matches = options.speed.confident_matches = 100000;  // always lost
    options.heading.frame_cue_in_parallel = parallel;
    RepeatEngine engine;
    ASSERT_TRUE(LoadEngine(engine, options));
    ASSERT_TRUE(engine.Start(1).ok());
    EXPECT_FALSE(engine.expects_heading_cue()) << "tracking: the cue is made only if read";
    for (int i = 0; i < 2; ++i) {
      readings.push_back(engine.Step(Frame(8, 40, 0), {0, 90, 2}).heading_cue);
      EXPECT_TRUE(engine.expects_heading_cue()) << "lost: the next frame's cue is made aside";
    }
  }
  ASSERT_EQ(readings.size(), 4u);
  ASSERT_TRUE(readings[0].confident);
  for (const HeadingCueReading& r : readings) {
    EXPECT_EQ(r.keyframe, readings[0].keyframe);
    EXPECT_EQ(r.correction_deg, readings[0].correction_deg);
    EXPECT_EQ(r.score, readings[0].score);
  }
}

// Zoomed in 1.4x past the route's last keyframe, most features are larger
// than when they were taught: the size relation leaves the end keyframe
// 14-20 matches, under a threshold of 40, where every size keeps 60-80.
TEST_F(Repeat, FeaturesGrownPastTheEndKeyframeStillSteerUnlessOnlyTheSizeRelationMay) {
  const auto tracked_frames = [&](SteeringMatches steering) {
    RepeatOptions options = SmallIndex();
    options.steering = steering;
    options.min_matches = 40;
    options.speed.confident_matches = std::max(options.speed.confident_matches, 40);
    // Spread out past the keyframe, the route would end there
    // (ReachOptions::final_past_expansion); what is tested is the steering.
    options.reach.final_past_expansion = 0.099;
    RepeatEngine engine;
    EXPECT_TRUE(LoadEngine(engine, options));
    EXPECT_TRUE(engine.Start(engine.segment_count() - 1).ok());
    int tracked = 0;
    for (int i = kFrames + 30; i < kFrames + 36; ++i) {
      const RepeatStep step = engine.Step(Frame(i), {0.05 * i, 90, 2});
      EXPECT_TRUE(step.status.ok()) << step.status.ToString();
      tracked += step.state == RepeatState::kTracking ? 1 : 0;
    }
    return tracked;
  };
  EXPECT_EQ(tracked_frames(SteeringMatches::kSizeRelation), 0);
  EXPECT_EQ(tracked_frames(SteeringMatches::kSizeRelationElseAnySize), 6);
  EXPECT_EQ(tracked_frames(SteeringMatches::kAnySize), 6);
}

TEST_F(Repeat, AnUnknownSteeringChoiceIsRefused) {
  RepeatOptions options;
  options.steering = static_cast<SteeringMatches>(7);
  EXPECT_NE(options.Check().message().find("steering"), std::string::npos);
}

// A frame whose descriptors have drifted (noise, as a changed light
// leaves them): asked to, the funnel lane steers by the looser distance
// stage's matches, which are more; the segment and the lost test are the
// tight filter's, the same either way.
TEST_F(Repeat, FewSteeringMatchesAreMadeMoreByALooserDistanceWhenAsked) {
  cv::Mat noisy = Frame(6), noise(noisy.size(), CV_16S);
  cv::randn(noise, 0, 12);
  cv::Mat sum;
  cv::add(noisy, noise, sum, cv::noArray(), CV_16S);
  sum.convertTo(noisy, CV_8U);
  const auto step_with = [&](bool loose) {
    RepeatOptions options = SmallIndex();
    options.loose_steering.enabled = loose;
    options.loose_steering.below_matches = 100000;  // whatever the tight ones number
    RepeatEngine engine;
    EXPECT_TRUE(LoadEngine(engine, options));
    EXPECT_TRUE(engine.Start(0).ok());
    return engine.Step(noisy, {0.3, 90, 2});
  };
  const RepeatStep tight = step_with(false), loose = step_with(true);
  ASSERT_TRUE(tight.status.ok() && loose.status.ok());
  ASSERT_EQ(tight.state, RepeatState::kTracking);
  EXPECT_EQ(loose.state, tight.state);
  EXPECT_EQ(loose.segment, tight.segment);
  EXPECT_EQ(loose.end_matches.after_ransac, tight.end_matches.after_ransac) << "the segment's evidence is the paper's";
  EXPECT_GT(loose.matched_points.size(), tight.matched_points.size() * 3 / 2);
  RepeatOptions bad;
  bad.loose_steering.distance_factor = 0;
  EXPECT_NE(bad.Check().message().find("loose_steering.distance_factor"), std::string::npos);
}

TEST_F(Repeat, AKidnappedStartIsFoundGlobally) {
  ASSERT_TRUE(engine_.Start().ok());
  const RepeatStep step = engine_.Step(Frame(kFrames / 2), {0, 90, 2});
  ASSERT_TRUE(step.status.ok());
  EXPECT_TRUE(step.relocalized);
  // Which segment holds frame 20 depends on where teach put keyframes; it
  // is neither end of the route.
  EXPECT_GT(step.segment, 0);
  EXPECT_LT(step.segment, engine_.segment_count() - 1);
}

TEST_F(Repeat, BadInputHoldsPositionWithAReason) {
  RepeatStep step = engine_.Step(Frame(0), {0, 90, 2});
  EXPECT_NE(step.status.message().find("Start()"), std::string::npos);
  ASSERT_TRUE(engine_.Start().ok());
  step = engine_.Step(Frame(0), {0, std::nan(""), 2});
  EXPECT_NE(step.status.message().find("not a finite number"), std::string::npos);
  EXPECT_EQ(step.forward_speed_mps, 0);
  cv::Mat small;
  cv::resize(Frame(0), small, {320, 240});
  step = engine_.Step(small, {0, 90, 2});
  EXPECT_NE(step.status.message().find("taught at 640x480"), std::string::npos);
  EXPECT_FALSE(engine_.Start(engine_.segment_count()).ok());
}

TEST_F(Repeat, ADarkerExposureIsCompensatedBeforeExtraction) {
  ASSERT_TRUE(engine_.Start(0).ok());
  ASSERT_GT(engine_.route().meta.at(1).mean_intensity, 0) << "thumbnails give each keyframe a brightness";
  const RepeatStep same = engine_.Step(Frame(2), {0, 90, 2});
  ASSERT_TRUE(same.status.ok());
  EXPECT_DOUBLE_EQ(same.exposure_gain, 1) << "the taught exposure needs no gain";
  cv::Mat dark;
  Frame(3).convertTo(dark, CV_8U, 0.6);
  const RepeatStep darker = engine_.Step(dark, {0.05, 90, 2});
  ASSERT_TRUE(darker.status.ok());
  EXPECT_GT(darker.exposure_gain, 1.4);
  EXPECT_LT(darker.exposure_gain, 1.9);
  EXPECT_GT(darker.end_matches.after_ransac, same.end_matches.after_ransac / 2)
      << "compensated, the darker frame still matches";
}

// Dusk's contrast, not only its exposure: a frame whose texture is
// flattened to a fifth (about its mean) keeps too few features for the
// gain to bring back; re-extracted locally equalized, it matches its
// keyframe again. The taught frame is never equalized.
TEST_F(Repeat, AStarvedFrameIsEqualizedAndMatchesAgain) {
  const auto step_on = [&](const cv::Mat& frame, double equalize_below) {
    RepeatOptions options = SmallIndex();
    options.exposure.equalize_below = equalize_below;
    RepeatEngine engine;
    EXPECT_TRUE(LoadEngine(engine, options));
    EXPECT_TRUE(engine.Start(0).ok());
    return engine.Step(frame, {0, 90, 2});
  };
  const RepeatStep taught = step_on(Frame(2), ExposureOptions{}.equalize_below);
  ASSERT_TRUE(taught.status.ok());
  EXPECT_FALSE(taught.equalized);
  cv::Mat flat;
  const double mean = cv::mean(Frame(2))[0];
  Frame(2).convertTo(flat, CV_8U, 0.2, 0.8 * mean);
  const RepeatStep plain = step_on(flat, 0);
  const RepeatStep equalized = step_on(flat, ExposureOptions{}.equalize_below);
  ASSERT_TRUE(plain.status.ok() && equalized.status.ok());
  EXPECT_FALSE(plain.equalized);
  EXPECT_TRUE(equalized.equalized);
  EXPECT_GT(equalized.end_matches.after_ransac, 2 * std::max(plain.end_matches.after_ransac, 5))
      << "plain " << plain.end_matches.after_ransac << ", equalized " << equalized.end_matches.after_ransac;
}

// Starved frames while tracking leave the light judged starved: once
// relocalizing, where only the route's mean feature count is known, frames
// stay equalized until a tracked frame is not starved.
TEST_F(Repeat, FramesStayEqualizedWhileRelocalizingAfterStarvedOnes) {
  RepeatOptions options = SmallIndex();
  options.relocalize_after_lost_frames = 1;
  RepeatEngine engine;
  ASSERT_TRUE(LoadEngine(engine, options));
  ASSERT_TRUE(engine.Start(0).ok());
  cv::Mat flat;
  const double mean = cv::mean(Frame(2))[0];
  Frame(2).convertTo(flat, CV_8U, 0.2, 0.8 * mean);
  ASSERT_TRUE(engine.Step(flat, {0, 90, 2}).equalized);
  EXPECT_FALSE(engine.exposure_reference().starved_light) << "tracking: the end keyframe's count judges";
  const cv::Mat blank(480, 640, CV_8U, cv::Scalar(128));
  RepeatStep step = engine.Step(blank, {0.05, 90, 2});
  ASSERT_EQ(step.state, RepeatState::kRelocalizing);
  EXPECT_TRUE(engine.exposure_reference().starved_light);
  step = engine.Step(Frame(2), {0.1, 90, 2});
  EXPECT_TRUE(step.equalized) << "prepared while relocalizing after starved frames";
  ASSERT_EQ(step.state, RepeatState::kTracking);
  step = engine.Step(Frame(3), {0.15, 90, 2});
  EXPECT_FALSE(step.equalized) << "tracking again, the end keyframe's count judges";
  EXPECT_FALSE(engine.exposure_reference().starved_light);
  // Equalizing off, never.
  options.exposure.equalize_below = 0;
  ASSERT_TRUE(LoadEngine(engine, options));
  ASSERT_TRUE(engine.Start(0).ok());
  EXPECT_FALSE(engine.Step(flat, {0, 90, 2}).equalized);
  EXPECT_FALSE(engine.Step(blank, {0.05, 90, 2}).equalized);
  EXPECT_FALSE(engine.Step(Frame(2), {0.1, 90, 2}).equalized);
}

// A lost frame that still matches its segment's start keyframe well knows
// its place: it flies on lost, never searching the whole route, while a
// frame that matches nothing counts towards relocalizing as before.
TEST_F(Repeat, ABlindEndKeyframeWithAWellMatchedStartIsNoReasonToRelocalize) {
  RepeatOptions options = SmallIndex();
  options.min_matches = options.speed.confident_matches = 100000;  // every frame lost
  RepeatEngine engine;
  ASSERT_TRUE(LoadEngine(engine, options));
  const std::vector<KeyframeMeta>& meta = engine.route().meta;
  // A frame just past keyframe 1: segment 1, its start keyframe in view.
  const int frame = static_cast<int>(std::lround(meta[1].timestamp / 0.05)) + 1;
  ASSERT_LT(frame, static_cast<int>(std::lround(meta[2].timestamp / 0.05)));
  const auto relocalizes_after = [&](int place_known_start_matches) {
    RepeatOptions o = options;
    o.place_known_start_matches = place_known_start_matches;
    EXPECT_TRUE(LoadEngine(engine, o));
    EXPECT_TRUE(engine.Start(1).ok());
    for (int i = 1; i <= 3 * o.relocalize_after_lost_frames; ++i) {
      const RepeatStep step = engine.Step(Frame(frame), {0.05 * i, 90, 2});
      EXPECT_GT(step.start_matches.after_ransac, 20) << "the start keyframe should be in view";
      if (step.state == RepeatState::kRelocalizing) return i;
      EXPECT_EQ(step.state, RepeatState::kLost);
      EXPECT_EQ(step.segment, 1);
    }
    return 0;
  };
  EXPECT_EQ(relocalizes_after(20), 0) << "searched the whole route with its place known";
  EXPECT_EQ(relocalizes_after(0), options.relocalize_after_lost_frames) << "off: Algorithm 3's count";
  RepeatOptions bad;
  bad.place_known_start_matches = -1;
  EXPECT_FALSE(bad.Check().ok());
}

TEST_F(Repeat, ARouteReadOnDemandFliesAsTheRouteInMemory) {
  const RepeatOptions options = SmallIndex();
  RepeatEngine engines[2];
  for (int cache : {0, 4}) {
    RouteLoadOptions load;
    load.cache_keyframes = cache;
    LoadedRoute route;
    ASSERT_TRUE(LoadRoute(*path_, &route, load).ok());
    ASSERT_GT(route.keyframes.size(), 4) << "the test route must be longer than the cache";
    EXPECT_EQ(route.keyframes.on_demand(), cache > 0);
    RepeatEngine& engine = engines[cache > 0 ? 1 : 0];
    ASSERT_TRUE(engine.Load(std::move(route), options).ok());
    ASSERT_TRUE(engine.Start().ok());
  }
  for (int i = 0; i < kFrames; i += 3) {
    const RepeatStep a = engines[0].Step(Frame(i), {0.05 * i, 90, 2});
    const RepeatStep b = engines[1].Step(Frame(i), {0.05 * i, 90, 2});
    ASSERT_TRUE(b.status.ok()) << b.status.ToString();
    EXPECT_EQ(a.segment, b.segment) << "frame " << i;
    EXPECT_EQ(a.scores, b.scores) << "frame " << i;
    EXPECT_EQ(a.desired_heading_deg, b.desired_heading_deg) << "frame " << i;
    EXPECT_LE(engines[1].route().keyframes.resident(), 12);
  }
}

// A turn taught on the spot (SpeedPolicyOptions::turn_overdue_after): a
// vehicle that stays in such a segment longer than the budget stops
// creeping forward and turns in place; facing the end keyframe's way, it
// has done the turn and moves on to the next segment though the view has
// not changed (SpeedPolicy::TurnDone).
TEST_F(Repeat, AnOverdueTurnTaughtOnTheSpotStopsCreepingThenEndsOnTheHeading) {
  LoadedRoute route;
  ASSERT_TRUE(LoadRoute(*path_, &route).ok());
  // The teacher's compass turned at 40 degrees a second all the way: every
  // segment is a turn on the spot to the speed policy.
  for (KeyframeMeta& m : route.meta) m.heading_deg = 90 + 40 * m.timestamp;
  const double segment_s = route.meta.at(1).timestamp - route.meta.at(0).timestamp;
  const double end_heading_deg = route.meta.at(1).heading_deg;
  ASSERT_GT(segment_s, 0);
  RepeatEngine engine;
  ASSERT_TRUE(engine.Load(std::move(route), SmallIndex()).ok());  // the default budget: 1.5
  ASSERT_TRUE(engine.Start(0).ok());
  // Held at the first segment's view, 8 degrees short of the turn's end,
  // while the clock runs to three times the budget; then facing its end.
  constexpr double kFrameS = 0.05;
  const double facing_s = 4.5 * segment_s + 0.5;
  int creeping = 0, overdue = 0, moved_on_at = -1;
  for (int i = 0; i * kFrameS < facing_s + 1 && moved_on_at < 0; ++i) {
    const double t = i * kFrameS;
    const double heading = t < facing_s ? end_heading_deg - 8 : end_heading_deg;
    const RepeatStep step = engine.Step(Frame(1), {t, heading, 2});
    ASSERT_TRUE(step.status.ok()) << step.status.ToString();
    if (step.state != RepeatState::kTracking) continue;
    if (t >= facing_s) {
      if (step.segment > 0) moved_on_at = i;
      continue;
    }
    ASSERT_EQ(step.segment, 0) << "moved on at " << t << " s before facing the turn's end";
    if (t < 1.5 * segment_s - kFrameS) {
      EXPECT_GT(step.forward_speed_mps, 0) << "within the budget at " << t << " s";
      ++creeping;
    } else if (t > 1.5 * segment_s + kFrameS) {
      EXPECT_EQ(step.forward_speed_mps, 0) << "overdue at " << t << " s";
      ++overdue;
    }
  }
  EXPECT_GT(creeping, 0);
  EXPECT_GT(overdue, 0) << "the vehicle never stayed in segment 0 past the budget";
  EXPECT_GE(moved_on_at, 0) << "facing the turn's end, the vehicle never moved on";
}

// The budget is the turn's, not a segment's: a tracker that flickers
// between two segments of one turn taught on the spot does not start it
// again at every flicker.
TEST_F(Repeat, FlickeringBetweenTheSegmentsOfATurnStillSpendsItsBudget) {
  LoadedRoute route;
  ASSERT_TRUE(LoadRoute(*path_, &route).ok());
  for (KeyframeMeta& m : route.meta) m.heading_deg = 90 + 40 * m.timestamp;  // one turn, all the way
  ASSERT_GE(route.meta.size(), 4u);
  const double two_segments_s = route.meta[2].timestamp - route.meta[0].timestamp;
  const double heading_deg = route.meta[1].heading_deg;
  RepeatEngine engine;
  ASSERT_TRUE(engine.Load(std::move(route), SmallIndex()).ok());
  ASSERT_TRUE(engine.Start(0).ok());
  // The views of the first two segments' middles by turns, facing between
  // them (no turn done), for three times the budget of both segments.
  constexpr double kFrameS = 0.05;
  std::set<int> segments;
  int overdue = 0;
  for (int i = 0; i * kFrameS < 4.5 * two_segments_s + 1; ++i) {
    const double t = i * kFrameS;
    const RepeatStep step = engine.Step(Frame(i % 2 == 0 ? 1 : 4), {t, heading_deg, 2});
    ASSERT_TRUE(step.status.ok()) << step.status.ToString();
    if (step.state != RepeatState::kTracking) continue;
    segments.insert(step.segment);
    if (t > 1.5 * two_segments_s + kFrameS && step.segment <= 1) {
      EXPECT_EQ(step.forward_speed_mps, 0) << "overdue at " << t << " s in segment " << step.segment;
      ++overdue;
    }
  }
  EXPECT_GE(segments.size(), 2u) << "the tracker never flickered; the test shows nothing";
  EXPECT_GT(overdue, 0);
}

// Before a turn taught on the spot a keyframe may never look reached (it
// was taught turning out of the leg); once the vehicle has flown towards
// it twice as far as the teacher could have in the segment's taught time
// it counts as reached (ReachOptions::approach_overdue_after).
TEST_F(Repeat, AnApproachToATurnFlownTwiceItsTaughtLengthEndsAtTheKeyframe) {
  // Straight along the first segment, turning at 40 degrees a second after.
  auto straight_then_turning = [](LoadedRoute* route) {
    const double corner_s = route->meta.at(1).timestamp;
    for (KeyframeMeta& m : route->meta) m.heading_deg = 90 + 40 * std::max(0.0, m.timestamp - corner_s);
    return corner_s - route->meta.at(0).timestamp;
  };
  // Held at the first segment's early view, which never grows: how far
  // (in the teacher's seconds) the vehicle flew before it moved on, or -1;
  // and, for a second after, the steps the tracker put back in segment 0.
  int stepped_back = 0;
  auto flown_before_moving_on = [&](const RepeatOptions& options, double* segment_s) {
    LoadedRoute route;
    EXPECT_TRUE(LoadRoute(*path_, &route).ok());
    *segment_s = straight_then_turning(&route);
    RepeatEngine engine;
    EXPECT_TRUE(engine.Load(std::move(route), options).ok());
    EXPECT_TRUE(engine.Start(0).ok());
    constexpr double kFrameS = 0.05;
    double flown_s = 0, speed = 0;
    for (int i = 0; flown_s < 4 * *segment_s + 1 && i < 2000; ++i) {
      flown_s += i > 0 ? kFrameS * speed / options.speed.cruise_speed_mps : 0;  // at the last command
      const RepeatStep step = engine.Step(Frame(1), {i * kFrameS, 90, 2});
      EXPECT_TRUE(step.status.ok()) << step.status.ToString();
      if (step.state == RepeatState::kTracking && step.segment > 0) {
        for (int j = 1; j <= 20; ++j) {
          const RepeatStep after = engine.Step(Frame(1), {(i + j) * kFrameS, 90, 2});
          stepped_back += after.state == RepeatState::kTracking && after.segment == 0 ? 1 : 0;
        }
        return flown_s;
      }
      speed = step.forward_speed_mps;
    }
    return -1.0;
  };
  double segment_s = 0;
  const double flown_s = flown_before_moving_on(SmallIndex(), &segment_s);
  ASSERT_GT(segment_s, 0);
  EXPECT_GT(flown_s, 2 * segment_s - 0.05) << "moved on before the bound";
  EXPECT_LT(flown_s, 2 * segment_s + 0.1) << "never moved on, or late";
  // The view still matches segment 0 best, but the approach stays flown.
  EXPECT_EQ(stepped_back, 0) << "the tracker stepped back into the approach and it began again";
  RepeatOptions unbounded = SmallIndex();
  unbounded.reach.approach_overdue_after = 0;
  EXPECT_EQ(flown_before_moving_on(unbounded, &segment_s), -1) << "without the bound the view alone must hold it";
}

// Started in the last segment with the final keyframe's own view: the
// views say "reached" at once, and with ReachOptions::final_after_flown the
// vehicle must first have flown that share of the segment's taught length
// by its ground speed (from where tracking began, the only place fixed on
// this straight route). The vehicle flies as told: its ground speed is the
// last command.
TEST_F(Repeat, TheFinalKeyframeWaitsUntilTheLastLegIsFlown) {
  auto flown_when_finished = [&](double after_flown, bool ground_speed, RouteOdometerReading* last_reading) {
    RepeatOptions options = SmallIndex();
    options.reach.final_after_flown = after_flown;
    RepeatEngine engine;
    EXPECT_TRUE(LoadEngine(engine, options));
    const int last = engine.segment_count() - 1;
    EXPECT_TRUE(engine.Start(last).ok());
    constexpr double kFrameS = 0.05;
    double flown_s = 0, speed = 0;
    for (int i = 0; i < 400; ++i) {
      flown_s += i > 0 ? kFrameS * speed / options.speed.cruise_speed_mps : 0;
      Telemetry telemetry{i * kFrameS, 90, 2};
      if (ground_speed) telemetry.forward_speed_mps = speed;
      const RepeatStep step = engine.Step(Frame(kFrames - 1), telemetry);
      EXPECT_TRUE(step.status.ok()) << step.status.ToString();
      *last_reading = step.odometer;
      if (step.state == RepeatState::kFinished) return flown_s;
      speed = step.forward_speed_mps;
    }
    return -1.0;
  };
  RouteOdometerReading reading;
  const double unbounded_s = flown_when_finished(0, true, &reading);
  const double without_speed_s = flown_when_finished(0.9, false, &reading);
  EXPECT_EQ(reading.fix_keyframe, -1) << "no ground speed, no dead reckoning";
  const double bounded_s = flown_when_finished(0.9, true, &reading);
  const double last_segment_s = reading.taught_to_end_s;
  ASSERT_GT(last_segment_s, 0.1) << "the last segment has no taught length";
  EXPECT_EQ(reading.fix_keyframe, engine_.segment_count() - 1) << "tracking began at the last segment's start";
  EXPECT_NEAR(reading.flown_s, bounded_s, 1e-9) << "the engine's dead reckoning against the test's";
  EXPECT_GE(unbounded_s, 0);
  EXPECT_LT(unbounded_s, 0.5 * last_segment_s) << "the views alone should end it at once";
  EXPECT_EQ(without_speed_s, unbounded_s) << "without a ground speed the views alone judge";
  EXPECT_GE(bounded_s, 0.9 * last_segment_s) << "ended before the bound";
  EXPECT_LT(bounded_s, 0.9 * last_segment_s + 0.15) << "never ended, or late";
}

// A turn taught on the spot fixes the place at its end keyframe
// (RouteOdometer): the bound counts from there.
TEST_F(Repeat, ATurnOnTheSpotFixesThePlaceAtItsEndKeyframe) {
  LoadedRoute route;
  ASSERT_TRUE(LoadRoute(*path_, &route).ok());
  // Segment 1 turns at 40 degrees a second, the others fly straight.
  const double turn_from = route.meta.at(1).timestamp, turn_to = route.meta.at(2).timestamp;
  for (KeyframeMeta& m : route.meta) {
    m.heading_deg = 90 + 40 * (std::clamp(m.timestamp, turn_from, turn_to) - turn_from);
  }
  RepeatEngine engine;
  ASSERT_TRUE(engine.Load(std::move(route), SmallIndex()).ok());
  ASSERT_TRUE(engine.Start(0).ok());
  RepeatStep step = engine.Step(Frame(1), {0, 90, 2, 0.0});
  EXPECT_EQ(step.odometer.fix_keyframe, 0) << "where tracking began";
  ASSERT_TRUE(engine.Start(1).ok());
  step = engine.Step(Frame(1), {0, 90, 2, 0.0});
  ASSERT_EQ(step.state, RepeatState::kTracking);
  EXPECT_EQ(step.odometer.fix_keyframe, 2) << "in the turn: its end keyframe";
  EXPECT_NEAR(step.odometer.taught_to_end_s, engine.route().meta.back().timestamp - engine.route().meta[2].timestamp,
              1e-9);
  step = engine.Step(Frame(1), {0.05, 90, 2, 1e9});
  EXPECT_EQ(step.odometer.fix_keyframe, -1) << "an absurd ground speed is none, and loses the count";
  step = engine.Step(Frame(1), {0.1, 90, 2, 0.0});
  EXPECT_EQ(step.odometer.fix_keyframe, 2) << "the turn fixes it again";
  ASSERT_TRUE(engine.Start().ok());
  step = engine.Step(Frame(kFrames - 1), {0, 90, 2, 0.0});
  ASSERT_TRUE(step.relocalized);
  EXPECT_EQ(step.odometer.fix_keyframe, -1) << "a global localization's segment is no place fix";
}

// A route with a climb taught on the spot: keyframe 0 at 2 m, keyframe 1
// 8 frames into the flight, then 8 frames climbing to 4 m in place (the
// view shifts down by 4 scene pixels a frame: nothing moves sideways),
// keyframe 2, and 8 frames on. Each frame is 0.05 s.
class ClimbRoute : public Repeat {
 protected:
  static constexpr int kClimbFrames = 8;
  static cv::Mat Climbing(int j) { return Frame(8, 0, -4.0 * j); }
  static double ClimbHeight(int j) { return 2 + 2.0 * j / kClimbFrames; }
  void SetUp() override {
    if (scene_->empty()) GTEST_SKIP() << "graf1.png not installed";
    path = (fs::temp_directory_path() / ("retrace_climb_" + std::to_string(getpid()) + ".route")).string();
    fs::remove(path);
    TeachOptions teach_options;
    teach_options.every_n_frames = 8;
    TeachRecorder teach;
    ASSERT_TRUE(teach.Start(path, teach_options).ok());
    int frame = 0;
    auto offer = [&](const cv::Mat& image, double height_m) {
      ASSERT_TRUE(teach.Offer(image, {0.05 * frame++, 90.0, height_m}).status.ok());
    };
    for (int i = 0; i < 8; ++i) offer(Frame(i), 2);
    for (int j = 0; j < kClimbFrames; ++j) offer(Climbing(j), ClimbHeight(j));
    for (int i = 8; i <= 16; ++i) offer(Frame(i, 0, -4.0 * kClimbFrames), 4);
    ASSERT_TRUE(teach.Finish().ok());
  }
  void TearDown() override { fs::remove(path); }
  // The climb's options: the defaults (the height test at 0.1 m).
  static RepeatOptions Judged(double max_hold_s = 4) {
    RepeatOptions options = SmallIndex();
    options.climbs.max_hold_s = max_hold_s;
    return options;
  }
  // Flown from the climb segment's start, held at its middle view, with
  // the altimeter climbing `rate` per frame: the steps until the engine
  // moved on (the last step is the first in the next segment).
  std::vector<RepeatStep> FlyTheClimb(const RepeatOptions& options, double rate, int frames) {
    LoadedRoute route;
    EXPECT_TRUE(LoadRoute(path, &route).ok());
    RepeatEngine engine;
    EXPECT_TRUE(engine.Load(std::move(route), options).ok());
    const int climb = ClimbSegment(engine);
    EXPECT_TRUE(engine.Start(climb).ok());
    std::vector<RepeatStep> steps;
    for (int i = 0; i < frames; ++i) {
      steps.push_back(engine.Step(Climbing(kClimbFrames / 2), {i * 0.05, 90, std::min(2 + rate * i, 4.0)}));
      EXPECT_TRUE(steps.back().status.ok()) << steps.back().status.ToString();
      if (steps.back().segment != climb) break;
    }
    return steps;
  }
  // The segment whose keyframes were taught at 2 m and 4 m.
  static int ClimbSegment(const RepeatEngine& engine) {
    const auto& meta = engine.route().meta;
    for (std::size_t s = 0; s + 1 < meta.size(); ++s) {
      if (meta[s].altitude_m < 2.5 && meta[s + 1].altitude_m > 3.5) return static_cast<int>(s);
    }
    ADD_FAILURE() << "the taught route has no climb segment";
    return 0;
  }
  std::string path;
};

// The climb is hovered (the pilot climbed in place), aims at its end
// keyframe's 4 m, not the segment's mean, and ends within
// ClimbOnTheSpotOptions::height_within_m of it.
TEST_F(ClimbRoute, IsHoveredAndEndsAtItsEndKeyframesHeight) {
  const std::vector<RepeatStep> steps = FlyTheClimb(Judged(), 0.1, 40);
  ASSERT_GE(steps.size(), 2u);
  EXPECT_EQ(steps.back().segment, steps.front().segment + 1) << "never moved on";
  EXPECT_EQ(steps.size(), 20u) << "moves on at 3.9 m, within 0.1 m of 4 m, not before";
  for (std::size_t i = 0; i + 1 < steps.size(); ++i) {
    EXPECT_EQ(steps[i].forward_speed_mps, 0) << "step " << i;
    EXPECT_EQ(steps[i].lateral_speed_mps, 0) << "step " << i;
  }
  // Eq. 17 blends the altimeter with Z_0: at 2 m, half-way to the target.
  EXPECT_NEAR(steps.front().desired_height_m, 3, 0.1) << "aims at the end keyframe's 4 m";
}

// Hovering at the climb's start keyframe, whose view ends the segment
// before, the tracker can step back there: the hover holds, for as long
// as it may hold the climb; then the segment before is flown again (the
// vehicle was not at the climb after all).
TEST_F(ClimbRoute, AStepBackIntoTheSegmentBeforeKeepsTheHoverForAWhile) {
  LoadedRoute route;
  ASSERT_TRUE(LoadRoute(path, &route).ok());
  RepeatEngine engine;
  ASSERT_TRUE(engine.Load(std::move(route), Judged(/*max_hold_s=*/1)).ok());
  const int climb = ClimbSegment(engine);
  ASSERT_TRUE(engine.Start(climb).ok());
  int hovered_back = 0, flown_back = 0;
  for (int i = 0; i < 40; ++i) {
    const RepeatStep step = engine.Step(Frame(3), {i * 0.05, 90, 2});  // a view of segment 0
    ASSERT_TRUE(step.status.ok()) << step.status.ToString();
    if (step.segment != climb - 1) continue;
    EXPECT_EQ(flown_back > 0 && step.forward_speed_mps == 0, false) << "hovering again at " << i;
    (step.forward_speed_mps == 0 ? hovered_back : flown_back) += 1;
  }
  EXPECT_GT(hovered_back, 10) << "the step back flew on at once";
  EXPECT_GT(flown_back, 5) << "held there for good";
}

TEST_F(ClimbRoute, AHoverTheAltimeterNeverEndsIsCutShort) {
  const std::vector<RepeatStep> steps = FlyTheClimb(Judged(/*max_hold_s=*/1), 0, 100);
  ASSERT_GE(steps.size(), 2u);
  EXPECT_EQ(steps.back().segment, steps.front().segment + 1) << "held there for good";
  // Taught over 8 frames (0.4 s), then 1 s more: 28 frames of 0.05 s.
  EXPECT_NEAR(static_cast<double>(steps.size()), 30, 2);
}

TEST_F(ClimbRoute, OffItIsCreptThroughAndJudgedByTheViews) {
  RepeatOptions off = SmallIndex();
  off.climbs.height_within_m = 0;
  const std::vector<RepeatStep> steps = FlyTheClimb(off, 0.1, 40);
  ASSERT_FALSE(steps.empty());
  EXPECT_GT(steps.front().forward_speed_mps, 0) << "creeps";
  EXPECT_NEAR(steps.front().desired_height_m, 2.5, 0.1) << "the segment's mean, 3 m";
}

// Segment 0 flown forward, taught (here) climbing 2 m: the views say it
// was not on the spot, so it is flown as before, whatever the rate.
TEST_F(Repeat, AClimbFlownForwardIsNotHovered) {
  LoadedRoute route;
  ASSERT_TRUE(LoadRoute(*path_, &route).ok());
  for (std::size_t k = 1; k < route.meta.size(); ++k) route.meta[k].altitude_m = 4;
  RepeatEngine engine;
  ASSERT_TRUE(engine.Load(std::move(route), SmallIndex()).ok());  // the height test on, by default
  ASSERT_TRUE(engine.Start(0).ok());
  const RepeatStep step = engine.Step(Frame(1), {0, 90, 2});
  ASSERT_TRUE(step.status.ok()) << step.status.ToString();
  ASSERT_EQ(step.state, RepeatState::kTracking);
  EXPECT_GT(step.forward_speed_mps, 0);
  EXPECT_NEAR(step.desired_height_m, 2.5, 0.1) << "the segment's mean, 3 m";
}

}  // namespace
}  // namespace retrace

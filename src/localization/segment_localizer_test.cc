#include "retrace/localization/segment_localizer.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "src/testing/synthetic_route.h"

namespace retrace {
namespace {

using testing::CameraPose;
using testing::RenderView;
using testing::SyntheticView;

// A straight route along +z: keyframes every 2 m from z = 0 to z = 20
// (10 segments); segment k lies between z = 2k and z = 2k + 2.
class StraightRoute : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = testing::MakeCorridorScene(3000, 12, 5, 4, 90, 1);
    for (int k = 0; k <= 10; ++k) {
      SyntheticView view = RenderView(scene_, Pose(2.0 * k), noise_, random_);
      reference_landmarks_.push_back(view.landmark_of);
      ASSERT_TRUE(keyframes_.Add(view.features).ok());
    }
  }
  static CameraPose Pose(double z) { return {0, 0, z, 0}; }
  SyntheticView Current(double z) { return RenderView(scene_, Pose(z), noise_, random_); }

  testing::SyntheticScene scene_;
  testing::ViewNoise noise_;
  std::mt19937_64 random_{2};
  KeyframeSet keyframes_;
  std::vector<std::vector<int>> reference_landmarks_;
};

TEST_F(StraightRoute, SizedMethodsFindTheSegmentOfForwardMotion) {
  for (LocalizationMethod method :
       {LocalizationMethod::kMethodII, LocalizationMethod::kMethodIII, LocalizationMethod::kInlierCount}) {
    LocalizerOptions options;
    options.method = method;
    SegmentLocalizer localizer(&keyframes_, options);
    for (int segment = 0; segment < 10; ++segment) {
      const LocalizationResult r = localizer.LocalizeGlobal(Current(2.0 * segment + 1.0).features);
      ASSERT_TRUE(r.status.ok()) << r.status.ToString();
      ASSERT_EQ(r.candidates.size(), 10u);
      EXPECT_EQ(r.best_segment, segment) << LocalizationMethodName(method);
      EXPECT_GT(r.best_score, 0);
      EXPECT_LT(r.entropy, std::log2(10.0));
    }
  }
}

TEST_F(StraightRoute, MethodOneFavoursKeyframesWithFewFeatures) {
  // Further along this corridor fewer landmarks remain ahead, so later
  // keyframes hold fewer features. Eq. 1 divides by that count: without the
  // size relation, a segment ahead of the vehicle can win on ratios alone.
  // This is the weakness retrace's inlier count removes.
  ASSERT_GT(keyframes_.features(2).size(), keyframes_.features(8).size());
  LocalizerOptions options;
  options.method = LocalizationMethod::kMethodI;
  SegmentLocalizer localizer(&keyframes_, options);
  int ahead = 0, behind = 0;
  for (int segment = 0; segment < 10; ++segment) {
    const LocalizationResult r = localizer.LocalizeGlobal(Current(2.0 * segment + 1.0).features);
    ASSERT_TRUE(r.status.ok());
    ASSERT_GE(r.best_segment, 0);
    ahead += r.best_segment > segment ? 1 : 0;
    behind += r.best_segment < segment ? 1 : 0;
  }
  EXPECT_GT(ahead, behind);
}

TEST_F(StraightRoute, SizeRelationRemovesTheKeyframeBehindAsAnEnd) {
  SegmentLocalizer localizer(&keyframes_, {});
  const SyntheticView current = Current(9.0);  // in segment 4, past keyframe 4
  std::vector<SegmentEvidence> evidence;
  const std::vector<int> segments = {3, 4};
  ASSERT_TRUE(localizer.ComputeEvidence(current.features, segments, &evidence).ok());
  ASSERT_EQ(evidence.size(), 2u);
  // Segment 3 would need keyframe 4 ahead of the vehicle; its features are
  // smaller than the current ones, so the size relation removes most.
  EXPECT_GT(evidence[0].end_plain.after_ransac, 30);
  EXPECT_LT(evidence[0].end_sized.after_size, evidence[0].end_sized.after_distance / 4);
  // In segment 4 both ends agree with forward motion.
  EXPECT_GT(evidence[1].start_sized.after_ransac, 30);
  EXPECT_GT(evidence[1].end_sized.after_ransac, 30);
  EXPECT_EQ(evidence[1].start_reference_features, static_cast<int>(keyframes_.features(4).size()));
}

TEST_F(StraightRoute, EndMatchesAreTrueCorrespondencesWithTheNextKeyframe) {
  SegmentLocalizer localizer(&keyframes_, {});
  const SyntheticView current = Current(5.0);
  const LocalizationResult r = localizer.LocalizeWindow(current.features, 2, 1);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.candidates, (std::vector<int>{1, 2, 3}));
  ASSERT_EQ(r.best_segment, 2);
  ASSERT_GT(r.end_matches.size(), 30u);
  int correct = 0;
  for (const FilteredMatch& m : r.end_matches) {
    correct += current.landmark_of[m.current] == reference_landmarks_[3][m.reference] ? 1 : 0;
  }
  EXPECT_GE(correct, static_cast<int>(r.end_matches.size()) - 1);
}

TEST_F(StraightRoute, EndMatchesOfAnySizeKeepTheFeaturesGrownPastTheEndKeyframe) {
  SegmentLocalizer localizer(&keyframes_, {});
  const SyntheticView current = Current(8.6);  // just past keyframe 4, segment 3's end
  const std::vector<int> segment3 = {3};
  const LocalizationResult r = localizer.Localize(current.features, segment3);
  ASSERT_TRUE(r.status.ok());
  std::vector<FilteredMatch> any_size;
  ASSERT_TRUE(localizer.LastEndMatchesAnySize(current.features, 3, &any_size).ok());
  EXPECT_LT(r.end_matches.size() * 2, any_size.size());
  ASSERT_GT(any_size.size(), 30u);
  int correct = 0;
  for (const FilteredMatch& m : any_size) {
    correct += current.landmark_of[m.current] == reference_landmarks_[4][m.reference] ? 1 : 0;
  }
  EXPECT_GE(correct, static_cast<int>(any_size.size()) - 1);
  EXPECT_EQ(localizer.LastEndMatchesAnySize(current.features, 4, &any_size).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(localizer.LastEndMatchesAnySize(FeatureSet{}, 3, &any_size).code(), StatusCode::kInvalidArgument);
}

TEST_F(StraightRoute, EndMatchesBeforeTheHomographyHoldEveryEndMatchAndKeepTheSizeRelation) {
  SegmentLocalizer localizer(&keyframes_, {});
  const SyntheticView current = Current(5.0);
  const std::vector<int> segment2 = {2};
  const LocalizationResult r = localizer.Localize(current.features, segment2);
  ASSERT_TRUE(r.status.ok());
  ASSERT_GT(r.end_matches.size(), 30u);
  std::vector<FilteredMatch> before;
  ASSERT_TRUE(localizer.LastEndMatchesBeforeHomography(current.features, 2, &before).ok());
  EXPECT_GE(before.size(), r.end_matches.size());
  for (const FilteredMatch& m : r.end_matches) {
    EXPECT_TRUE(
        std::any_of(before.begin(), before.end(),
                    [&](const FilteredMatch& b) { return b.current == m.current && b.reference == m.reference; }))
        << "match " << m.current << " -> " << m.reference << " is missing";
  }
  const FeatureSet& end = keyframes_.features(3);
  for (const FilteredMatch& m : before) {
    EXPECT_LE(current.features.keypoints[m.current].size, end.keypoints[m.reference].size) << "kEnd: not grown past it";
  }
  EXPECT_EQ(localizer.LastEndMatchesBeforeHomography(current.features, 4, &before).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_TRUE(before.empty());
  EXPECT_EQ(localizer.LastEndMatchesBeforeHomography(FeatureSet{}, 2, &before).code(), StatusCode::kInvalidArgument);
}

// A changed light raises the right matches' distances (here: more flipped
// bits in the current view than at teach); a looser distance stage keeps
// more of them, and the homography still keeps out the wrong ones.
TEST_F(StraightRoute, EndMatchesWithinALooserDistanceKeepMoreRightMatches) {
  SegmentLocalizer localizer(&keyframes_, {});
  testing::ViewNoise relit = noise_;
  relit.flipped_bits = 40;
  const SyntheticView current = RenderView(scene_, Pose(5.0), relit, random_);
  const std::vector<int> segment2 = {2};
  const LocalizationResult r = localizer.Localize(current.features, segment2);
  ASSERT_TRUE(r.status.ok());
  std::vector<FilteredMatch> paper, loose;
  ASSERT_TRUE(localizer.LastEndMatchesWithin(current.features, 2, SegmentEnd::kEnd, 0.5, &paper).ok());
  EXPECT_EQ(paper.size(), r.end_matches.size()) << "at the paper's factor, the chain that scored the segment";
  ASSERT_TRUE(localizer.LastEndMatchesWithin(current.features, 2, SegmentEnd::kEnd, 1.0, &loose).ok());
  EXPECT_GT(loose.size(), paper.size() * 3 / 2);
  int right = 0;
  for (const FilteredMatch& m : loose) {
    right += current.landmark_of[m.current] == reference_landmarks_[3][m.reference] ? 1 : 0;
  }
  EXPECT_GE(right, static_cast<int>(loose.size()) * 95 / 100);
  const FeatureSet& end = keyframes_.features(3);
  for (const FilteredMatch& m : loose) {
    EXPECT_LE(current.features.keypoints[m.current].size, end.keypoints[m.reference].size) << "kEnd: not grown past it";
  }
  EXPECT_EQ(localizer.LastEndMatchesWithin(current.features, 2, SegmentEnd::kEnd, 0, &loose).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(localizer.LastEndMatchesWithin(current.features, 4, SegmentEnd::kEnd, 1.0, &loose).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_TRUE(loose.empty());
}

TEST_F(StraightRoute, IndexedGlobalLocalizationAgreesWithExhaustive) {
  KeyframeIndex index;
  KeyframeIndexOptions index_options;
  index_options.vocabulary_size = 512;
  index_options.training_descriptors = 8000;
  ASSERT_TRUE(index.Build(keyframes_, index_options).ok());
  LocalizerOptions options;
  options.method = LocalizationMethod::kInlierCount;
  SegmentLocalizer localizer(&keyframes_, options);
  localizer.SetIndex(&index);
  for (int segment = 0; segment < 10; ++segment) {
    const LocalizationResult r = localizer.LocalizeGlobal(Current(2.0 * segment + 1.0).features);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    EXPECT_EQ(r.best_segment, segment);
    EXPECT_LE(r.candidates.size(), 9u);  // 3 proposals and their neighbours
  }
}

// Sharing the keyframes over threads changes when the work is done, never
// what it finds: every score and every surviving match is the same.
TEST_F(StraightRoute, ThreadsDoNotChangeTheResult) {
  for (LocalizationMethod method : {LocalizationMethod::kMethodI, LocalizationMethod::kMethodIII}) {
    LocalizerOptions one_thread;
    one_thread.method = method;
    one_thread.threads = 1;
    LocalizerOptions three_threads = one_thread;
    three_threads.threads = 3;
    SegmentLocalizer serial(&keyframes_, one_thread);
    SegmentLocalizer parallel(&keyframes_, three_threads);
    for (double z : {1.0, 7.5, 16.2}) {
      const FeatureSet current = Current(z).features;
      const LocalizationResult a = serial.LocalizeGlobal(current);
      const LocalizationResult b = parallel.LocalizeGlobal(current);
      ASSERT_TRUE(a.status.ok() && b.status.ok());
      EXPECT_EQ(a.best_segment, b.best_segment);
      EXPECT_EQ(a.scores, b.scores) << LocalizationMethodName(method) << " at z = " << z;
      ASSERT_EQ(a.end_matches.size(), b.end_matches.size());
      for (std::size_t i = 0; i < a.end_matches.size(); ++i) {
        EXPECT_EQ(a.end_matches[i].current, b.end_matches[i].current);
        EXPECT_EQ(a.end_matches[i].reference, b.end_matches[i].reference);
      }
    }
  }
  LocalizerOptions none;
  none.threads = 0;
  EXPECT_NE(none.Check().message().find("threads must be 1-64"), std::string::npos);
}

TEST_F(StraightRoute, BadInputIsReportedNotCrashed) {
  SegmentLocalizer localizer(&keyframes_, {});
  SyntheticView current = Current(3.0);
  const std::vector<int> off_route = {10};
  LocalizationResult r = localizer.Localize(current.features, off_route);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("not on the route"), std::string::npos);

  current.features.image_width = 320;
  r = localizer.LocalizeGlobal(current.features);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("taught at 640x480"), std::string::npos);

  KeyframeSet single;
  ASSERT_TRUE(single.Add(Current(0).features).ok());
  SegmentLocalizer lonely(&single, {});
  r = lonely.LocalizeGlobal(Current(0).features);
  EXPECT_EQ(r.status.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status.message().find("at least 2"), std::string::npos);

  FeatureSet no_features;
  no_features.image_width = 640;
  no_features.image_height = 480;
  r = localizer.LocalizeGlobal(no_features);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.best_segment, -1);  // nothing matched: no winner, not segment 0
}

TEST(KeyframeSet, RefusesKeyframesOfAnotherSize) {
  KeyframeSet set;
  FeatureSet a;
  a.image_width = 640;
  a.image_height = 480;
  ASSERT_TRUE(set.Add(a).ok());
  FeatureSet b = a;
  b.image_height = 360;
  const Status status = set.Add(b);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("640x360"), std::string::npos);
  FeatureSet unsized;
  EXPECT_FALSE(set.Add(unsized).ok());
}

TEST(ScoreSegment, IsTheFormulaOfEachMethod) {
  SegmentEvidence e;
  e.start_reference_features = 200;
  e.end_reference_features = 100;
  e.start_plain.after_ransac = 50;
  e.end_plain.after_ransac = 40;
  e.start_sized.after_ransac = 20;
  e.end_sized.after_ransac = 30;
  EXPECT_DOUBLE_EQ(ScoreSegment(LocalizationMethod::kMethodI, e), 0.5 * (0.25 + 0.4));  // Eq. 1
  EXPECT_DOUBLE_EQ(ScoreSegment(LocalizationMethod::kMethodII, e), 0.5 * (0.1 + 0.3));  // Eq. 2
  EXPECT_DOUBLE_EQ(ScoreSegment(LocalizationMethod::kMethodIII, e), 0.1 * 0.3);         // Eq. 8-9
  EXPECT_DOUBLE_EQ(ScoreSegment(LocalizationMethod::kInlierCount, e), 50.0);
  e.end_reference_features = 0;  // a keyframe without features scores nothing
  EXPECT_DOUBLE_EQ(ScoreSegment(LocalizationMethod::kMethodIII, e), 0.0);
}

TEST(ScoreEntropy, IsEq10OverNormalisedScores) {
  const std::vector<double> uniform = {0.2, 0.2, 0.2, 0.2};
  EXPECT_DOUBLE_EQ(ScoreEntropy(uniform), 2.0);
  const std::vector<double> certain = {0, 5, 0, 0};
  EXPECT_DOUBLE_EQ(ScoreEntropy(certain), 0.0);
  const std::vector<double> halves = {3, 3, 0, 0};
  EXPECT_DOUBLE_EQ(ScoreEntropy(halves), 1.0);
  const std::vector<double> nothing = {0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_DOUBLE_EQ(ScoreEntropy(nothing), 3.0);
  EXPECT_DOUBLE_EQ(ScoreEntropy({}), 0.0);
}

}  // namespace
}  // namespace retrace

namespace retrace {
namespace {

TEST(KeyframeIndex, ExplainsMisuse) {
  KeyframeIndex index;
  FeatureSet query;
  std::vector<double> scores;
  EXPECT_EQ(index.Score(query, &scores).code(), StatusCode::kFailedPrecondition);
  KeyframeSet empty;
  EXPECT_NE(index.Build(empty).message().find("no features"), std::string::npos);
  KeyframeIndexOptions options;
  options.vocabulary_size = 1;
  EXPECT_FALSE(options.Check().ok());
  options = {};
  options.training_descriptors = 10;
  EXPECT_FALSE(options.Check().ok());
}

TEST(KeyframeIndex, RanksTheKeyframeAQueryCameFrom) {
  // Five keyframes of unrelated random descriptors; a query made of noisy
  // copies of keyframe 3's descriptors must score keyframe 3 highest.
  std::mt19937_64 random(9);
  KeyframeSet set;
  std::vector<FeatureSet> frames;
  for (int k = 0; k < 5; ++k) {
    FeatureSet f;
    f.image_width = 640;
    f.image_height = 480;
    for (int i = 0; i < 300; ++i) {
      Descriptor d;
      for (auto& byte : d) byte = static_cast<std::uint8_t>(random());
      f.descriptors.push_back(d);
      f.keypoints.push_back({});
    }
    frames.push_back(f);
    ASSERT_TRUE(set.Add(f).ok());
  }
  KeyframeIndexOptions options;
  options.vocabulary_size = 256;
  options.training_descriptors = 1500;
  KeyframeIndex index;
  ASSERT_TRUE(index.Build(set, options).ok());
  EXPECT_EQ(index.vocabulary_size(), 256);
  FeatureSet query = frames[3];
  std::uniform_int_distribution<int> bit(0, 255);
  for (Descriptor& d : query.descriptors) {
    for (int f = 0; f < 10; ++f) {
      const int b = bit(random);
      d[b / 8] ^= static_cast<std::uint8_t>(0x80u >> (b % 8));
    }
  }
  std::vector<double> scores;
  ASSERT_TRUE(index.Score(query, &scores).ok());
  ASSERT_EQ(scores.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    if (k != 3) {
      EXPECT_GT(scores[3], 2 * scores[k]) << k;
    }
  }
  std::vector<int> segments;
  ASSERT_TRUE(index.CandidateSegments(query, 2, &segments).ok());
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_TRUE((segments[0] == 2 || segments[0] == 3) && (segments[1] == 2 || segments[1] == 3));
}

}  // namespace
}  // namespace retrace

#include "retrace/localization/match_filter.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace retrace {
namespace {

FeatureSet Features(const std::vector<Keypoint>& keypoints) {
  FeatureSet f;
  f.keypoints = keypoints;
  f.descriptors.resize(keypoints.size());
  f.image_width = 640;
  f.image_height = 480;
  return f;
}

Keypoint At(float x, float y, float size) {
  Keypoint k;
  k.x = x;
  k.y = y;
  k.size = size;
  return k;
}

TEST(FilterByDistance, KeepsMatchesUpToHalfTheMeanDistance) {
  // Mean of 10, 20, 30, 100 is 40: the paper's 0.5 x mean is 20, and a
  // match exactly at the limit stays (the paper removes "> 0.5 Mean").
  std::vector<BestTwoMatch> nearest = {
      {0, 10, 1, 50}, {1, 20, 2, 60}, {2, 30, 0, 70}, {3, 100, 1, 120}, {-1, kNoDistance, -1, kNoDistance}};
  std::vector<FilteredMatch> kept;
  EXPECT_DOUBLE_EQ(FilterByDistance(nearest, 0.5, &kept), 40.0);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].current, 0);
  EXPECT_EQ(kept[0].reference, 0);
  EXPECT_EQ(kept[1].current, 1);
  EXPECT_EQ(kept[1].distance, 20);
  // A looser factor keeps more.
  FilterByDistance(nearest, 1.0, &kept);
  EXPECT_EQ(kept.size(), 3u);
}

TEST(FilterByDistance, NoCandidatesGivesNothing) {
  std::vector<FilteredMatch> kept{{1, 2, 3}};
  EXPECT_EQ(FilterByDistance({}, 0.5, &kept), 0.0);
  EXPECT_TRUE(kept.empty());
}

TEST(FilterBySize, FollowsAlgorithm2ForEachEndOfTheSegment) {
  // Current features of sizes 10, 20, 30 all matched to reference features
  // of size 20.
  const FeatureSet current = Features({At(1, 1, 10), At(2, 2, 20), At(3, 3, 30)});
  const FeatureSet reference = Features({At(1, 1, 20), At(2, 2, 20), At(3, 3, 20)});
  const std::vector<FilteredMatch> all = {{0, 0, 5}, {1, 1, 5}, {2, 2, 5}};

  std::vector<FilteredMatch> m = all;
  FilterBySize(current, reference, SegmentEnd::kStart, 0.0, &m);  // keyframe s: grown or equal
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].current, 1);
  EXPECT_EQ(m[1].current, 2);

  m = all;
  FilterBySize(current, reference, SegmentEnd::kEnd, 0.0, &m);  // keyframe s+1: shrunk or equal
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].current, 0);
  EXPECT_EQ(m[1].current, 1);

  m = all;
  FilterBySize(current, reference, SegmentEnd::kAny, 0.0, &m);
  EXPECT_EQ(m.size(), 3u);

  // 50 % tolerance lets the size-10 feature count as "grown" from 20.
  m = all;
  FilterBySize(current, reference, SegmentEnd::kStart, 0.5, &m);
  EXPECT_EQ(m.size(), 3u);
}

// Points related by a known homography, plus gross outliers.
struct HomographyCase {
  FeatureSet current, reference;
  std::vector<FilteredMatch> matches;
  int inliers = 0;
};

HomographyCase MakeHomographyCase(int inliers, int outliers, std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<float> x(30, 610), y(30, 450);
  const cv::Matx33d h(1.1, 0.02, 12, -0.03, 1.05, -8, 1e-5, 2e-5, 1);
  HomographyCase c;
  std::vector<Keypoint> cur, ref;
  for (int i = 0; i < inliers + outliers; ++i) {
    const Keypoint r = At(x(random), y(random), 20);
    cv::Vec3d p = h * cv::Vec3d(r.x, r.y, 1);
    Keypoint k = At(static_cast<float>(p[0] / p[2]), static_cast<float>(p[1] / p[2]), 25);
    if (i >= inliers) k = At(x(random), y(random), 25);  // matched to the wrong place
    ref.push_back(r);
    cur.push_back(k);
    c.matches.push_back({i, i, 10});
  }
  c.current = Features(cur);
  c.reference = Features(ref);
  c.inliers = inliers;
  return c;
}

TEST(FilterByHomography, KeepsTheMatchesThatFitAndIsReproducible) {
  HomographyCase c = MakeHomographyCase(60, 40, 7);
  MatchFilterOptions options;
  std::vector<FilteredMatch> first = c.matches;
  ASSERT_TRUE(FilterByHomography(c.current, c.reference, options, &first));
  // Outliers land anywhere in the image; one may fall within 3 px by chance.
  EXPECT_GE(first.size(), 60u);
  EXPECT_LE(first.size(), 62u);
  int true_inliers = 0;
  for (const FilteredMatch& m : first) true_inliers += m.current < c.inliers ? 1 : 0;
  EXPECT_EQ(true_inliers, 60);
  std::vector<FilteredMatch> second = c.matches;
  ASSERT_TRUE(FilterByHomography(c.current, c.reference, options, &second));
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(first[i].current, second[i].current);
}

TEST(FilterByHomography, TooFewMatchesKeepNone) {
  HomographyCase c = MakeHomographyCase(5, 0, 3);
  std::vector<FilteredMatch> m = c.matches;
  EXPECT_FALSE(FilterByHomography(c.current, c.reference, MatchFilterOptions{}, &m));
  EXPECT_TRUE(m.empty());
}

TEST(FilterMatches, ReportsWhatEachStageRemoved) {
  HomographyCase c = MakeHomographyCase(50, 20, 11);
  // Nearest neighbours: the 70 pairs above at distance 10, plus 30 more
  // current features whose nearest is far (distance 200): the mean is
  // (70 x 10 + 30 x 200) / 100 = 67, so the distance stage drops those 30.
  std::vector<Keypoint> cur = c.current.keypoints;
  for (int i = 0; i < 30; ++i) cur.push_back(At(100, 100, 5));
  FeatureSet current = Features(cur);
  std::vector<BestTwoMatch> nearest;
  for (int i = 0; i < 70; ++i) nearest.push_back({i, 10, -1, kNoDistance});
  for (int i = 0; i < 30; ++i) nearest.push_back({0, 200, -1, kNoDistance});
  std::vector<FilteredMatch> out;
  const MatchFilterStats stats =
      FilterMatches(current, c.reference, nearest, SegmentEnd::kStart, MatchFilterOptions{}, &out);
  ASSERT_TRUE(stats.status.ok()) << stats.status.ToString();
  EXPECT_EQ(stats.candidates, 100);
  EXPECT_EQ(stats.after_distance, 70);
  EXPECT_EQ(stats.removed_by_distance(), 30);
  EXPECT_EQ(stats.after_size, 70);  // current features are 25 px, references 20 px
  EXPECT_GE(stats.after_ransac, 50);
  EXPECT_LE(stats.after_ransac, 52);
  EXPECT_EQ(stats.after_ransac, static_cast<int>(out.size()));
  EXPECT_TRUE(stats.homography_found);
  EXPECT_NEAR(stats.mean_distance, 67.0, 1e-9);

  // At the far end of a segment, the same features are "too big" and go.
  const MatchFilterStats at_end =
      FilterMatches(current, c.reference, nearest, SegmentEnd::kEnd, MatchFilterOptions{}, &out);
  EXPECT_EQ(at_end.after_size, 0);
  EXPECT_EQ(at_end.removed_by_size(), 70);
  EXPECT_TRUE(out.empty());
}

TEST(FilterMatches, RejectsInconsistentInput) {
  const FeatureSet one = Features({At(1, 1, 10)});
  std::vector<FilteredMatch> out;
  EXPECT_FALSE(FilterMatches(one, one, {}, SegmentEnd::kAny, {}, &out).status.ok());
  const std::vector<BestTwoMatch> past_end = {{5, 1, -1, kNoDistance}};
  const MatchFilterStats stats = FilterMatches(one, one, past_end, SegmentEnd::kAny, {}, &out);
  EXPECT_EQ(stats.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(stats.status.message().find("reference features"), std::string::npos);
}

TEST(MatchFilterOptions, CheckExplainsWhatIsWrong) {
  EXPECT_TRUE(MatchFilterOptions{}.Check().ok());
  MatchFilterOptions o;
  o.distance_factor = 0;
  EXPECT_NE(o.Check().message().find("distance_factor"), std::string::npos);
  o = {};
  o.size_tolerance = -0.1;
  EXPECT_NE(o.Check().message().find("size_tolerance"), std::string::npos);
  o = {};
  o.ransac_confidence = 1;
  EXPECT_NE(o.Check().message().find("ransac_confidence"), std::string::npos);
  o = {};
  o.ransac_min_matches = 3;
  EXPECT_NE(o.Check().message().find("4"), std::string::npos);
  o = {};
  o.ransac_reprojection_px = std::nan("");
  EXPECT_FALSE(o.Check().ok());
}

}  // namespace
}  // namespace retrace

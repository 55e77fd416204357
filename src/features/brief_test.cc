#include "retrace/features/brief.h"

#include <bit>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "retrace/features/fast_hessian.h"
#include "retrace/features/integral_image.h"
#include "src/features/brief_pattern.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

int Hamming(const Descriptor& a, const Descriptor& b) {
  int d = 0;
  for (int i = 0; i < kBriefBytes; ++i) d += std::popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return d;
}

// Straight from the definition: bit k (MSB first) is box(p1) < box(p2).
Descriptor ReferenceDescriptor(const IntegralImage& integral, int x, int y, int kernel) {
  Descriptor d{};
  const int h = kernel / 2;
  for (int k = 0; k < internal::kBriefTests; ++k) {
    const internal::BriefTest& t = internal::kBriefPattern[static_cast<std::size_t>(k)];
    const auto box = [&](int px, int py) { return integral.BoxSum(px - h, py - h, px + h + 1, py + h + 1); };
    if (box(x + t.x1, y + t.y1) < box(x + t.x2, y + t.y2)) {
      d[static_cast<std::size_t>(k / 8)] |= static_cast<std::uint8_t>(0x80u >> (k % 8));
    }
  }
  return d;
}

// Every coordinate inside the radius, no degenerate test, and the
// documented Gaussian: mean 0, sigma 48 / 5.
void ExpectDocumentedGaussianDraw(const BriefPattern& pattern) {
  double sum = 0, sum2 = 0;
  for (const BriefTest& t : pattern) {
    for (int v : {t.x1, t.y1, t.x2, t.y2}) {
      EXPECT_LE(std::abs(v), internal::kBriefPatternRadius);
      sum += v;
      sum2 += v * v;
    }
    EXPECT_FALSE(t.x1 == t.x2 && t.y1 == t.y2) << "degenerate test";
  }
  const double n = 4.0 * internal::kBriefTests;
  const double mean = sum / n;
  const double sigma = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 1.0);
  EXPECT_NEAR(sigma, 48.0 / 5.0, 1.0);
}

TEST(BriefPattern, IsTheDocumentedGaussianDraw) { ExpectDocumentedGaussianDraw(internal::kBriefPattern); }

TEST(BriefPattern, RandomDrawsFollowTheSameDistribution) {
  for (std::uint64_t seed : {1u, 2u, 3u, 20160527u}) {
    SCOPED_TRACE(seed);
    const BriefPattern pattern = RandomBriefPattern(seed);
    ExpectDocumentedGaussianDraw(pattern);
    EXPECT_EQ(pattern, RandomBriefPattern(seed)) << "a seed must always give the same pattern";
    EXPECT_NE(pattern, DefaultBriefPattern());
  }
  EXPECT_NE(RandomBriefPattern(1), RandomBriefPattern(2));
}

TEST(BriefOptions, DefaultsAreThePapersAndChecked) {
  BriefOptions options;
  EXPECT_EQ(options.bytes, 32);
  EXPECT_EQ(options.patch_size, 48);
  EXPECT_EQ(options.kernel_size, 9);
  EXPECT_TRUE(options.Check().ok());
  options.kernel_size = 8;
  EXPECT_NE(options.Check().message().find("kernel_size"), std::string::npos);
  options = {};
  options.bytes = 64;
  EXPECT_NE(options.Check().message().find("bytes"), std::string::npos);
  options = {};
  options.patch_size = 32;
  EXPECT_NE(options.Check().message().find("patch_size"), std::string::npos);
}

TEST(BriefExtractor, MatchesTheDefinitionBitForBit) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  FastHessianDetector detector;
  std::vector<Keypoint> keypoints;
  ASSERT_TRUE(detector.Detect(image, &keypoints).status.ok());
  IntegralImage integral;
  ASSERT_TRUE(integral.Compute(image).ok());
  for (int kernel : {9, 5}) {
    BriefOptions options;
    options.kernel_size = kernel;
    BriefExtractor brief(options);
    std::vector<Keypoint> kept = keypoints;
    std::vector<Descriptor> descriptors;
    const DescribeStats stats = brief.Compute(image, &kept, &descriptors);
    ASSERT_TRUE(stats.status.ok());
    ASSERT_EQ(descriptors.size(), kept.size());
    ASSERT_GT(kept.size(), 1000u);
    for (std::size_t i = 0; i < kept.size(); i += 7) {
      const Descriptor expected = ReferenceDescriptor(integral, static_cast<int>(std::lround(kept[i].x)),
                                                      static_cast<int>(std::lround(kept[i].y)), kernel);
      ASSERT_EQ(descriptors[i], expected) << "keypoint " << i << " kernel " << kernel;
    }
  }
}

TEST(BriefExtractor, UsesTheGivenPattern) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  FastHessianDetector detector;
  std::vector<Keypoint> keypoints;
  ASSERT_TRUE(detector.Detect(image, &keypoints).status.ok());
  std::vector<Descriptor> standard, same, swapped;
  std::vector<Keypoint> k1 = keypoints, k2 = keypoints, k3 = keypoints;
  ASSERT_TRUE(BriefExtractor().Compute(image, &k1, &standard).status.ok());
  BriefOptions copy;
  copy.pattern = std::make_shared<const BriefPattern>(DefaultBriefPattern());
  ASSERT_TRUE(BriefExtractor(copy).Compute(image, &k2, &same).status.ok());
  EXPECT_EQ(same, standard);
  // Swapping the two points of every test complements each bit, except
  // where the two boxes are exactly equal (both comparisons false).
  auto reversed = std::make_shared<BriefPattern>(DefaultBriefPattern());
  for (BriefTest& t : *reversed) t = {t.x2, t.y2, t.x1, t.y1};
  BriefOptions flip;
  flip.pattern = reversed;
  ASSERT_TRUE(BriefExtractor(flip).Compute(image, &k3, &swapped).status.ok());
  ASSERT_EQ(swapped.size(), standard.size());
  long differing = 0;
  for (std::size_t i = 0; i < standard.size(); ++i) differing += Hamming(standard[i], swapped[i]);
  EXPECT_GT(static_cast<double>(differing), 0.95 * 256.0 * static_cast<double>(standard.size()));
  // A pattern reaching outside the patch is refused with the offending test.
  auto wide = std::make_shared<BriefPattern>(DefaultBriefPattern());
  (*wide)[17].x1 = 40;
  BriefOptions bad;
  bad.pattern = wide;
  EXPECT_NE(bad.Check().message().find("test 17"), std::string::npos);
}

TEST(BriefExtractor, DropsBorderKeypointsAndSaysWhich) {
  const cv::Mat image(100, 120, CV_8UC1, cv::Scalar(90));
  BriefExtractor brief;
  ASSERT_EQ(brief.BorderMargin(), 27);
  std::vector<Keypoint> keypoints(6);
  keypoints[0].x = 26.4f, keypoints[0].y = 50;  // rounds to 26: too close
  keypoints[1].x = 27.0f, keypoints[1].y = 50;  // first column that fits
  keypoints[2].x = 92.0f, keypoints[2].y = 27;  // last column (119 - 27) and first row
  keypoints[3].x = 93.0f, keypoints[3].y = 50;  // one past the last column
  keypoints[4].x = std::nanf(""), keypoints[4].y = 50;
  keypoints[5].x = 60.0f, keypoints[5].y = 72.6f;  // rounds to row 73 > 100 - 1 - 27
  keypoints[1].response = 1, keypoints[2].response = 2;
  std::vector<Descriptor> descriptors;
  std::vector<int> dropped;
  const DescribeStats stats = brief.Compute(image, &keypoints, &descriptors, &dropped);
  ASSERT_TRUE(stats.status.ok());
  EXPECT_EQ(stats.described, 2);
  EXPECT_EQ(stats.dropped_border, 4);
  EXPECT_EQ(dropped, (std::vector<int>{0, 3, 4, 5}));
  ASSERT_EQ(keypoints.size(), 2u);
  EXPECT_EQ(keypoints[0].response, 1);
  EXPECT_EQ(keypoints[1].response, 2);
  EXPECT_EQ(descriptors.size(), 2u);
}

TEST(BriefExtractor, BadInputGivesStatus) {
  BriefExtractor brief;
  std::vector<Keypoint> keypoints(1);
  std::vector<Descriptor> descriptors(3);
  DescribeStats stats = brief.Compute(cv::Mat(), &keypoints, &descriptors);
  EXPECT_EQ(stats.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(stats.status.message().find("BRIEF: image is empty"), std::string::npos);
  EXPECT_TRUE(descriptors.empty());
  stats = brief.Compute(cv::Mat(50, 50, CV_64FC1, cv::Scalar(0)), &keypoints, &descriptors);
  EXPECT_NE(stats.status.message().find("8 bits"), std::string::npos);
  BriefOptions bad;
  bad.kernel_size = 2;
  BriefExtractor bad_brief(bad);
  stats = bad_brief.Compute(cv::Mat(50, 50, CV_8UC1, cv::Scalar(0)), &keypoints, &descriptors);
  EXPECT_NE(stats.status.message().find("kernel_size"), std::string::npos);
}

// Pure translation and a brightness offset leave the comparisons unchanged,
// so corresponding descriptors are identical while unrelated ones differ in
// about half their bits: the descriptor is discriminative, not constant.
TEST(BriefExtractor, InvariantToTranslationAndBrightnessDistinctOtherwise) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  const int dx = 7, dy = 4;
  cv::Mat moved;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(image, moved, shift, image.size(), cv::INTER_NEAREST);
  moved = moved * 0.8 + 20;  // gain and offset, no saturation at 255 * 0.8 + 20
  FastHessianDetector detector;
  std::vector<Keypoint> kp;
  ASSERT_TRUE(detector.Detect(image, &kp).status.ok());
  // Keep points whose patch is inside both images, so both keep the same.
  std::erase_if(kp, [&](const Keypoint& k) {
    return k.x < 40 || k.y < 40 || k.x > static_cast<float>(image.cols - 40 - dx) ||
           k.y > static_cast<float>(image.rows - 40 - dy);
  });
  kp.resize(std::min<std::size_t>(kp.size(), 500));
  std::vector<Keypoint> kp_moved = kp;
  for (Keypoint& k : kp_moved) k.x += dx, k.y += dy;
  BriefExtractor brief;
  std::vector<Descriptor> a, b;
  ASSERT_TRUE(brief.Compute(image, &kp, &a).status.ok());
  ASSERT_TRUE(brief.Compute(moved, &kp_moved, &b).status.ok());
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 300u);
  double same = 0, other = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    same += Hamming(a[i], b[i]);
    other += Hamming(a[i], b[(i + 37) % b.size()]);
  }
  same /= static_cast<double>(a.size());
  other /= static_cast<double>(a.size());
  EXPECT_LT(same, 8.0);  // rounding of 0.8 x can flip near-ties only
  EXPECT_GT(other, 90.0);
}

TEST(BriefExtractor, SteeredSurvivesRotationUprightDoesNot) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  const testing::QuarterTurnPairs turn = testing::PairThroughQuarterTurn(image, 600);
  const cv::Mat& rotated = turn.rotated;
  std::vector<Keypoint> pa, pb;
  for (const auto& [i, j] : turn.pairs) {
    pa.push_back(turn.a[i]);
    pb.push_back(turn.b[j]);
  }
  ASSERT_GT(pa.size(), 100u);
  auto mean_distance = [&](bool steered) {
    BriefOptions options;
    options.steered = steered;
    BriefExtractor brief(options);
    std::vector<Keypoint> ka = pa, kb = pb;
    std::vector<Descriptor> da, db;
    std::vector<int> dropped_a, dropped_b;
    EXPECT_TRUE(brief.Compute(image, &ka, &da, &dropped_a).status.ok());
    EXPECT_TRUE(brief.Compute(rotated, &kb, &db, &dropped_b).status.ok());
    double sum = 0;
    int n = 0;
    // Compare only pairs where both sides were kept.
    std::size_t ia = 0, ib = 0, ja = 0, jb = 0;
    for (std::size_t i = 0; i < pa.size(); ++i) {
      const bool drop_a = ja < dropped_a.size() && dropped_a[ja] == static_cast<int>(i);
      const bool drop_b = jb < dropped_b.size() && dropped_b[jb] == static_cast<int>(i);
      if (drop_a) ++ja;
      if (drop_b) ++jb;
      if (!drop_a && !drop_b) {
        sum += Hamming(da[ia], db[ib]);
        ++n;
      }
      if (!drop_a) ++ia;
      if (!drop_b) ++ib;
    }
    EXPECT_GT(n, 50);
    return sum / n;
  };
  const double steered = mean_distance(true);
  const double upright = mean_distance(false);
  EXPECT_LT(steered, 40.0);
  EXPECT_GT(upright, 90.0);
}

}  // namespace
}  // namespace retrace

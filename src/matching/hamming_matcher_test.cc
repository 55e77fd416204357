#include "retrace/matching/hamming_matcher.h"

#include <random>

#include <gtest/gtest.h>
#include <hwy/targets.h>
#include <opencv2/features2d.hpp>

#include "retrace/features/feature_extractor.h"
#include "retrace/features/opencv_interop.h"
#include "src/matching/hamming_kernels.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

std::vector<Descriptor> RandomDescriptors(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Descriptor> out(n);
  for (Descriptor& d : out) {
    for (auto& byte : d) byte = static_cast<std::uint8_t>(rng());
  }
  return out;
}

// Near-duplicates make many equal distances, so tie-breaking is exercised.
std::vector<Descriptor> Perturbed(const std::vector<Descriptor>& base, std::size_t n, int flips, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Descriptor> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = base[rng() % base.size()];
    for (int f = 0; f < flips; ++f) {
      const unsigned bit = rng() % 256;
      out[i][bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    }
  }
  return out;
}

void ExpectSameAsBFMatcher(const std::vector<Descriptor>& query, const std::vector<Descriptor>& train,
                           const std::vector<BestTwoMatch>& ours) {
  std::vector<std::vector<cv::DMatch>> theirs;
  cv::BFMatcher(cv::NORM_HAMMING).knnMatch(DescriptorsToMat(query), DescriptorsToMat(train), theirs, 2);
  ASSERT_EQ(theirs.size(), ours.size());
  for (std::size_t q = 0; q < ours.size(); ++q) {
    ASSERT_GE(theirs[q].size(), 1u);
    EXPECT_EQ(ours[q].best_train, theirs[q][0].trainIdx) << "query " << q;
    EXPECT_EQ(ours[q].best_distance, static_cast<int>(theirs[q][0].distance)) << "query " << q;
    if (theirs[q].size() > 1) {
      EXPECT_EQ(ours[q].second_train, theirs[q][1].trainIdx) << "query " << q;
      EXPECT_EQ(ours[q].second_distance, static_cast<int>(theirs[q][1].distance)) << "query " << q;
    } else {
      EXPECT_EQ(ours[q].second_train, -1);
    }
  }
}

TEST(HammingDistance, CountsDifferingBits) {
  Descriptor a{}, b{};
  EXPECT_EQ(HammingDistance(a, b), 0);
  b[0] = 0x81;
  b[31] = 0xff;
  EXPECT_EQ(HammingDistance(a, b), 10);
  a.fill(0xff);
  b.fill(0);
  EXPECT_EQ(HammingDistance(a, b), 256);
}

// Every compiled SIMD path, on sizes around the vector widths and with many
// ties, against the scalar definition and against OpenCV.
TEST(HammingMatcher, EveryTargetEqualsScalarAndBFMatcher) {
  const auto base = RandomDescriptors(40, 1);
  int targets = 0;
  for (const std::int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    ASSERT_STREQ(MatcherSimdTarget(), hwy::TargetName(target));
    SCOPED_TRACE(hwy::TargetName(target));
    ++targets;
    for (std::size_t n : {1u, 2u, 3u, 7u, 8u, 9u, 31u, 33u, 300u}) {
      const auto train = Perturbed(base, n, 3, static_cast<unsigned>(n));
      const auto query = Perturbed(base, 23, 5, 99);
      HammingMatcher matcher(train);
      std::vector<BestTwoMatch> simd, scalar(query.size());
      matcher.MatchBestTwo(query, &simd);
      internal::BestTwoScalar(train.data(), train.size(), query.data(), query.size(), scalar.data());
      for (std::size_t q = 0; q < query.size(); ++q) {
        ASSERT_EQ(simd[q].best_train, scalar[q].best_train) << "n " << n << " q " << q;
        ASSERT_EQ(simd[q].best_distance, scalar[q].best_distance);
        ASSERT_EQ(simd[q].second_train, scalar[q].second_train) << "n " << n << " q " << q;
        ASSERT_EQ(simd[q].second_distance, scalar[q].second_distance);
      }
      ExpectSameAsBFMatcher(query, train, simd);

      std::vector<HammingMatch> knn;
      matcher.MatchKnn(query, 3, &knn);
      std::vector<std::vector<cv::DMatch>> theirs;
      cv::BFMatcher(cv::NORM_HAMMING).knnMatch(DescriptorsToMat(query), DescriptorsToMat(train), theirs, 3);
      for (std::size_t q = 0; q < query.size(); ++q) {
        for (std::size_t r = 0; r < 3; ++r) {
          const HammingMatch& m = knn[q * 3 + r];
          EXPECT_EQ(m.query, static_cast<int>(q));
          if (r < theirs[q].size()) {
            EXPECT_EQ(m.train, theirs[q][r].trainIdx);
            EXPECT_EQ(m.distance, static_cast<int>(theirs[q][r].distance));
          } else {
            EXPECT_EQ(m.train, -1);
          }
        }
      }
    }
  }
  hwy::SetSupportedTargetsForTest(0);
  EXPECT_GE(targets, 2);
}

TEST(HammingMatcher, RandomThousandByThousandEqualsBFMatcher) {
  const auto train = RandomDescriptors(1000, 5);
  const auto query = RandomDescriptors(1000, 6);
  std::vector<BestTwoMatch> ours;
  HammingMatcher(train).MatchBestTwo(query, &ours);
  ExpectSameAsBFMatcher(query, train, ours);
}

TEST(HammingMatcher, RealDescriptorsEqualBFMatcher) {
  const cv::Mat a = testing::LoadOpenCvSample("graf1.png");
  const cv::Mat b = testing::LoadOpenCvSample("graf3.png");
  if (a.empty() || b.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1/graf3.png");
  FeatureExtractor extractor;
  FeatureSet fa, fb;
  ASSERT_TRUE(extractor.Extract(a, &fa).status.ok());
  ASSERT_TRUE(extractor.Extract(b, &fb).status.ok());
  std::vector<BestTwoMatch> ours;
  HammingMatcher(fb.descriptors).MatchBestTwo(fa.descriptors, &ours);
  ExpectSameAsBFMatcher(fa.descriptors, fb.descriptors, ours);

  std::vector<HammingMatch> mutual;
  MatchMutual(fa.descriptors, fb.descriptors, &mutual);
  std::vector<cv::DMatch> cross;
  cv::BFMatcher(cv::NORM_HAMMING, true)
      .match(DescriptorsToMat(fa.descriptors), DescriptorsToMat(fb.descriptors), cross);
  ASSERT_EQ(mutual.size(), cross.size());
  for (std::size_t i = 0; i < cross.size(); ++i) {
    EXPECT_EQ(mutual[i].query, cross[i].queryIdx);
    EXPECT_EQ(mutual[i].train, cross[i].trainIdx);
    EXPECT_EQ(mutual[i].distance, static_cast<int>(cross[i].distance));
  }
  EXPECT_GT(mutual.size(), 200u);
}

TEST(HammingMatcher, EmptySetsGiveNoMatches) {
  const auto some = RandomDescriptors(5, 2);
  std::vector<BestTwoMatch> out;
  HammingMatcher empty;
  empty.MatchBestTwo(some, &out);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[0].best_train, -1);
  EXPECT_EQ(out[0].best_distance, kNoDistance);
  HammingMatcher(some).MatchBestTwo({}, &out);
  EXPECT_TRUE(out.empty());
  std::vector<HammingMatch> mutual{HammingMatch{}};
  MatchMutual(some, {}, &mutual);
  EXPECT_TRUE(mutual.empty());
  std::vector<HammingMatch> knn;
  empty.MatchKnn(some, 2, &knn);
  ASSERT_EQ(knn.size(), 10u);
  EXPECT_EQ(knn[3].train, -1);
  EXPECT_EQ(knn[3].query, 1);
}

}  // namespace
}  // namespace retrace

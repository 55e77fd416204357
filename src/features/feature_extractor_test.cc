#include "retrace/features/feature_extractor.h"

#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "src/testing/test_data.h"

namespace retrace {
namespace {

TEST(FeatureExtractor, SameAsDetectThenDescribe) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  FeatureExtractor extractor;
  FeatureSet features;
  const ExtractionStats stats = extractor.Extract(image, &features);
  ASSERT_TRUE(stats.status.ok()) << stats.status.ToString();
  EXPECT_EQ(features.image_width, image.cols);
  EXPECT_EQ(features.image_height, image.rows);
  ASSERT_EQ(features.keypoints.size(), features.descriptors.size());
  EXPECT_EQ(stats.detection.keypoints, stats.description.described + stats.description.dropped_border);

  FastHessianDetector detector;
  BriefExtractor brief;
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor> descriptors;
  ASSERT_TRUE(detector.Detect(image, &keypoints).status.ok());
  ASSERT_TRUE(brief.Compute(image, &keypoints, &descriptors).status.ok());
  ASSERT_EQ(keypoints.size(), features.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    EXPECT_EQ(keypoints[i].x, features.keypoints[i].x);
    EXPECT_EQ(descriptors[i], features.descriptors[i]);
  }
}

TEST(FeatureExtractor, ReportsBadInputAndBadOptions) {
  FeatureExtractor extractor;
  FeatureSet features;
  features.keypoints.resize(3);
  ExtractionStats stats = extractor.Extract(cv::Mat(), &features);
  EXPECT_EQ(stats.status.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(features.empty());
  stats = extractor.Extract(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), &features);
  EXPECT_NE(stats.status.message().find("at least"), std::string::npos);

  FeatureExtractorOptions options;
  options.descriptor.steered = true;  // but the detector stays upright
  EXPECT_NE(options.Check().message().find("upright"), std::string::npos);
  FeatureExtractor bad(options);
  stats = bad.Extract(cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)), &features);
  EXPECT_FALSE(stats.status.ok());
}

}  // namespace
}  // namespace retrace

// Counting replacement of the global allocation functions, on only while a
// test asks: the "no heap allocation per warm frame" contract, measured.
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace retrace {
namespace {

TEST(FeatureExtractor, WarmFramesAllocateNothing) {
  const cv::Mat image = testing::LoadOpenCvSample("leuvenA.jpg");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("leuvenA.jpg");
  FeatureExtractor extractor;
  FeatureSet features;
  ASSERT_TRUE(extractor.Extract(image, &features).status.ok());  // warms the buffers
  ASSERT_TRUE(extractor.Extract(image, &features).status.ok());
  g_allocations = 0;
  g_counting = true;
  const ExtractionStats stats = extractor.Extract(image, &features);
  g_counting = false;
  ASSERT_TRUE(stats.status.ok());
  EXPECT_GT(features.size(), 500u);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations in one warm frame";
}

}  // namespace
}  // namespace retrace

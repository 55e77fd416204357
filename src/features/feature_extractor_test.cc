#include "retrace/features/feature_extractor.h"

#include <gtest/gtest.h>

#include "src/testing/allocation_counter.h"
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

TEST(FeatureExtractor, WarmFramesAllocateNothing) {
  const cv::Mat image = testing::LoadOpenCvSample("leuvenA.jpg");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("leuvenA.jpg");
  FeatureExtractor extractor;
  FeatureSet features;
  ASSERT_TRUE(extractor.Extract(image, &features).status.ok());  // warms the buffers
  ASSERT_TRUE(extractor.Extract(image, &features).status.ok());
  testing::StartCountingAllocations();
  const ExtractionStats stats = extractor.Extract(image, &features);
  const long allocations = testing::StopCountingAllocations();
  ASSERT_TRUE(stats.status.ok());
  EXPECT_GT(features.size(), 500u);
  EXPECT_EQ(allocations, 0) << "heap allocations in one warm frame";
}

}  // namespace
}  // namespace retrace

#include "retrace/features/fast_hessian.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/features/integral_image.h"
#include "retrace/features/opencv_interop.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

// A synthetic scene with blobs of known position and radius.
cv::Mat BlobImage(int width, int height, const std::vector<cv::Point3f>& blobs) {
  cv::Mat image(height, width, CV_8UC1, cv::Scalar(40));
  for (const cv::Point3f& b : blobs) {
    cv::circle(image, cv::Point(static_cast<int>(b.x), static_cast<int>(b.y)), static_cast<int>(b.z), cv::Scalar(220),
               cv::FILLED, cv::LINE_AA);
  }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  return image;
}

TEST(FastHessianOptions, DefaultsArePapersAndValid) {
  const FastHessianOptions options;
  EXPECT_TRUE(options.Check().ok());
  EXPECT_EQ(options.hessian_threshold, 200.0);
  EXPECT_EQ(options.octaves, 4);
  EXPECT_EQ(options.layers_per_octave, 3);
  EXPECT_TRUE(options.upright);
  EXPECT_EQ(FastHessianOptions::FilterSize(0, 0), 9);
  EXPECT_EQ(FastHessianOptions::FilterSize(0, 3), 27);
  EXPECT_EQ(FastHessianOptions::FilterSize(1, 1), 30);
}

TEST(FastHessianOptions, CheckNamesTheBadField) {
  FastHessianOptions options;
  options.octaves = 0;
  Status status = options.Check();
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("octaves"), std::string::npos);

  options = {};
  options.hessian_threshold = std::nan("");
  EXPECT_NE(options.Check().message().find("hessian_threshold"), std::string::npos);

  options = {};
  options.mask = cv::Mat(10, 10, CV_32F);
  EXPECT_NE(options.Check().message().find("mask"), std::string::npos);
}

TEST(FastHessianDetector, BadInputGivesStatusNotCrash) {
  FastHessianDetector detector;
  std::vector<Keypoint> keypoints{Keypoint{}};
  DetectionStats stats = detector.Detect(cv::Mat(), &keypoints);
  EXPECT_EQ(stats.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(stats.status.message().find("empty"), std::string::npos);
  EXPECT_TRUE(keypoints.empty());

  stats = detector.Detect(cv::Mat(100, 100, CV_16UC1, cv::Scalar(0)), &keypoints);
  EXPECT_NE(stats.status.message().find("8 bits"), std::string::npos);

  stats = detector.Detect(cv::Mat(20, 300, CV_8UC1, cv::Scalar(0)), &keypoints);
  EXPECT_EQ(stats.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(stats.status.message().find("at least"), std::string::npos);

  FastHessianOptions bad;
  bad.layers_per_octave = 0;
  FastHessianDetector bad_detector(bad);
  stats = bad_detector.Detect(cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)), &keypoints);
  EXPECT_NE(stats.status.message().find("layers_per_octave"), std::string::npos);

  FastHessianOptions masked;
  masked.mask = cv::Mat(50, 50, CV_8UC1, cv::Scalar(255));
  FastHessianDetector masked_detector(masked);
  stats = masked_detector.Detect(cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)), &keypoints);
  EXPECT_NE(stats.status.message().find("mask is 50x50"), std::string::npos);
}

TEST(FastHessianDetector, FlatImageHasNoKeypoints) {
  FastHessianDetector detector;
  std::vector<Keypoint> keypoints;
  const DetectionStats stats = detector.Detect(cv::Mat(200, 200, CV_8UC1, cv::Scalar(128)), &keypoints);
  ASSERT_TRUE(stats.status.ok());
  EXPECT_TRUE(keypoints.empty());
}

TEST(FastHessianDetector, FindsBlobsAtTheirPositionAndScale) {
  // A disc of radius r responds most to the SURF filter whose scale
  // s = 1.2 * size / 9 is about r / sqrt(2) (the LoG blob relation).
  const std::vector<cv::Point3f> blobs = {{80, 80, 6}, {220, 90, 12}, {120, 230, 20}};
  const cv::Mat image = BlobImage(320, 320, blobs);
  FastHessianDetector detector;
  std::vector<Keypoint> keypoints;
  ASSERT_TRUE(detector.Detect(image, &keypoints).status.ok());
  for (const cv::Point3f& blob : blobs) {
    const Keypoint* best = nullptr;
    for (const Keypoint& k : keypoints) {
      if (std::hypot(k.x - blob.x, k.y - blob.y) < 2.0f && (!best || k.response > best->response)) best = &k;
    }
    ASSERT_NE(best, nullptr) << "no keypoint at blob " << blob;
    // Bright blob on dark ground: negative second derivatives, positive det,
    // negative trace.
    EXPECT_EQ(best->laplacian, -1);
    const float scale = 1.2f * best->size / 9.0f;
    EXPECT_NEAR(scale, blob.z / std::sqrt(2.0f), 0.35f * blob.z) << "blob " << blob;
  }
}

TEST(FastHessianDetector, OrderIsByResponseAndCapKeepsStrongest) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  FastHessianDetector all_detector;
  std::vector<Keypoint> all;
  ASSERT_TRUE(all_detector.Detect(image, &all).status.ok());
  ASSERT_GT(all.size(), 500u);
  EXPECT_TRUE(std::is_sorted(all.begin(), all.end(),
                             [](const Keypoint& a, const Keypoint& b) { return a.response > b.response; }));
  FastHessianOptions capped;
  capped.max_keypoints = 300;
  FastHessianDetector capped_detector(capped);
  std::vector<Keypoint> top;
  const DetectionStats stats = capped_detector.Detect(image, &top);
  ASSERT_EQ(top.size(), 300u);
  EXPECT_EQ(stats.dropped_by_cap, static_cast<int>(all.size()) - 300);
  for (std::size_t i = 0; i < top.size(); ++i) {
    EXPECT_EQ(top[i].x, all[i].x);
    EXPECT_EQ(top[i].response, all[i].response);
  }
}

TEST(FastHessianDetector, RegionMaskRemovesPointsOutsideIt) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  FastHessianOptions options;
  options.mask = cv::Mat(image.size(), CV_8UC1, cv::Scalar(0));
  options.mask(cv::Rect(0, 0, image.cols / 2, image.rows)).setTo(255);
  FastHessianDetector detector(options);
  std::vector<Keypoint> keypoints;
  const DetectionStats stats = detector.Detect(image, &keypoints);
  ASSERT_TRUE(stats.status.ok());
  EXPECT_GT(keypoints.size(), 100u);
  EXPECT_GT(stats.rejected_mask, 100);
  for (const Keypoint& k : keypoints) EXPECT_LT(std::lround(k.x), image.cols / 2);
}

TEST(FastHessianDetector, SizesFollowTheSurfScaleSpace) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  FastHessianDetector detector;
  std::vector<Keypoint> keypoints;
  ASSERT_TRUE(detector.Detect(image, &keypoints).status.ok());
  int octaves_seen[4] = {};
  for (const Keypoint& k : keypoints) {
    ASSERT_GE(k.octave, 0);
    ASSERT_LT(k.octave, 4);
    ++octaves_seen[k.octave];
    // Interpolated within one layer of the detecting filter: octave o spans
    // filters 9 << o ... 33 << o.
    EXPECT_GE(k.size, static_cast<float>(9 << k.octave));
    EXPECT_LE(k.size, static_cast<float>(33 << k.octave));
    EXPECT_EQ(k.size, std::round(k.size));
    EXPECT_EQ(k.angle, -1.0f);
    EXPECT_TRUE(k.laplacian == 1 || k.laplacian == -1);
  }
  for (int o = 0; o < 4; ++o) EXPECT_GT(octaves_seen[o], 0) << "octave " << o;
}

TEST(FastHessianDetector, ColourAndGreyGiveTheSamePoints) {
  const cv::Mat grey = testing::LoadOpenCvSample("graf1.png");
  if (grey.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  cv::Mat bgr;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  FastHessianDetector detector;
  std::vector<Keypoint> a, b;
  ASSERT_TRUE(detector.Detect(grey, &a).status.ok());
  ASSERT_TRUE(detector.Detect(bgr, &b).status.ok());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].x, b[i].x);
}

TEST(FastHessianDetector, OrientationFollowsImageRotation) {
  const cv::Mat image = testing::LoadOpenCvSample("graf1.png");
  if (image.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  // A quarter turn clockwise adds 90 degrees to every orientation.
  const testing::QuarterTurnPairs turn = testing::PairThroughQuarterTurn(image, 400);
  int compared = 0, agreeing = 0;
  for (const auto& [i, j] : turn.pairs) {
    ++compared;
    float diff = std::fmod(turn.b[j].angle - turn.a[i].angle - 90.0f + 720.0f, 360.0f);
    if (diff > 180.0f) diff = 360.0f - diff;
    if (diff < 10.0f) ++agreeing;
  }
  ASSERT_GT(compared, 100);
  EXPECT_GT(static_cast<double>(agreeing) / compared, 0.8);
}

// The acceptance check of the issue: the same kind of points as the
// reference SURF. On graf1 -> graf3 with the ground-truth homography, the
// reference implementation (upright, threshold 200) reaches repeatability
// 0.515 with 1427 correspondences.
TEST(FastHessianDetector, RepeatabilityOnGraffitiMatchesReferenceSurf) {
  const cv::Mat graf1 = testing::LoadOpenCvSample("graf1.png");
  const cv::Mat graf3 = testing::LoadOpenCvSample("graf3.png");
  const auto dir = testing::OpenCvSampleDir();
  if (graf1.empty() || graf3.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1/graf3.png");
  cv::FileStorage fs(*dir + "/H1to3p.xml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat h13;
  fs.getFirstTopLevelNode() >> h13;
  ASSERT_EQ(h13.size(), cv::Size(3, 3));

  FastHessianDetector detector;
  std::vector<Keypoint> k1, k3;
  ASSERT_TRUE(detector.Detect(graf1, &k1).status.ok());
  ASSERT_TRUE(detector.Detect(graf3, &k3).status.ok());
  std::vector<cv::KeyPoint> cv1 = ToCvKeyPoints(k1), cv3 = ToCvKeyPoints(k3);
  float repeatability = 0;
  int correspondences = 0;
  cv::evaluateFeatureDetector(graf1, graf3, h13, &cv1, &cv3, repeatability, correspondences);
  RecordProperty("repeatability", std::to_string(repeatability));
  RecordProperty("correspondences", correspondences);
  std::printf("graf1->graf3: %zu / %zu keypoints, repeatability %.3f, %d correspondences\n", k1.size(), k3.size(),
              repeatability, correspondences);
  EXPECT_GE(repeatability, 0.50f);
  EXPECT_GE(correspondences, 1200);
}

}  // namespace
}  // namespace retrace

// Google Benchmark targets for each feature-engine kernel, each beside the
// OpenCV peer it is measured against, on the same input. Whole-pipeline
// figures with a printed table come from `retrace bench features`.
#include <benchmark/benchmark.h>

#include <cstring>

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/features/feature_extractor.h"
#include "retrace/features/integral_image.h"
#include "retrace/features/opencv_interop.h"
#include "retrace/features/star_detector.h"
#include "retrace/matching/hamming_matcher.h"

namespace {

constexpr const char* kImage = "/usr/share/doc/opencv-doc/examples/data/leuvenA.jpg";
constexpr const char* kPair = "/usr/share/doc/opencv-doc/examples/data/leuvenB.jpg";

cv::Mat Load(const char* path) {
  cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (!image.empty()) cv::resize(image, image, {640, 480}, 0, 0, cv::INTER_AREA);
  return image;
}

const cv::Mat& Image() {
  static const cv::Mat image = Load(kImage);
  return image;
}

std::vector<retrace::Descriptor> Descriptors(const char* path) {
  retrace::FeatureExtractor extractor;
  retrace::FeatureSet features;
  extractor.Extract(Load(path), &features);
  features.descriptors.resize(std::min<std::size_t>(features.descriptors.size(), 1000));
  return features.descriptors;
}

bool SkipWithoutImage(benchmark::State& state) {
  if (!Image().empty()) return false;
  state.SkipWithError("opencv-doc sample leuvenA.jpg missing: install Debian's opencv-doc");
  return true;
}

void BM_IntegralImage(benchmark::State& state) {
  if (SkipWithoutImage(state)) return;
  retrace::IntegralImage integral;
  for (auto _ : state) benchmark::DoNotOptimize(integral.Compute(Image()));
}
BENCHMARK(BM_IntegralImage)->Unit(benchmark::kMicrosecond);

void BM_FastHessian640x480(benchmark::State& state) {
  if (SkipWithoutImage(state)) return;
  retrace::IntegralImage integral;
  retrace::FastHessianDetector detector;
  std::vector<retrace::Keypoint> keypoints;
  for (auto _ : state) {
    integral.Compute(Image());
    detector.Detect(integral, &keypoints);
  }
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
}
BENCHMARK(BM_FastHessian640x480)->Unit(benchmark::kMillisecond);

// The heading evaluation's alternative detector, capped like it (1600).
void BM_Star640x480(benchmark::State& state) {
  if (SkipWithoutImage(state)) return;
  retrace::StarOptions options;
  options.max_keypoints = 1600;
  retrace::StarDetector detector(options);
  std::vector<retrace::Keypoint> keypoints;
  for (auto _ : state) detector.Detect(Image(), &keypoints);
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
}
BENCHMARK(BM_Star640x480)->Unit(benchmark::kMillisecond);

void BM_Brief32(benchmark::State& state) {
  if (SkipWithoutImage(state)) return;
  retrace::IntegralImage integral;
  integral.Compute(Image());
  retrace::FastHessianDetector detector;
  std::vector<retrace::Keypoint> detected, keypoints;
  detector.Detect(integral, &detected);
  retrace::BriefExtractor brief;
  std::vector<retrace::Descriptor> descriptors;
  for (auto _ : state) {
    keypoints = detected;
    brief.Compute(integral, &keypoints, &descriptors);
  }
  state.counters["keypoints"] = static_cast<double>(detected.size());
}
BENCHMARK(BM_Brief32)->Unit(benchmark::kMicrosecond);

void BM_OrbDetectCompute1000(benchmark::State& state) {
  if (SkipWithoutImage(state)) return;
  cv::setNumThreads(1);
  cv::Ptr<cv::ORB> orb = cv::ORB::create(1000);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) orb->detectAndCompute(Image(), cv::noArray(), keypoints, descriptors);
}
BENCHMARK(BM_OrbDetectCompute1000)->Unit(benchmark::kMillisecond);

void BM_HammingBestTwo1000x1000(benchmark::State& state) {
  if (SkipWithoutImage(state)) return;
  const auto query = Descriptors(kImage);
  const retrace::HammingMatcher matcher(Descriptors(kPair));
  std::vector<retrace::BestTwoMatch> out;
  for (auto _ : state) matcher.MatchBestTwo(query, &out);
  state.SetLabel(retrace::MatcherSimdTarget());
}
BENCHMARK(BM_HammingBestTwo1000x1000)->Unit(benchmark::kMicrosecond);

void BM_BFMatcherKnn2_1000x1000(benchmark::State& state) {
  if (SkipWithoutImage(state)) return;
  cv::setNumThreads(1);
  const cv::Mat query = retrace::DescriptorsToMat(Descriptors(kImage)),
                train = retrace::DescriptorsToMat(Descriptors(kPair));
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> out;
  for (auto _ : state) {
    out.clear();
    matcher.knnMatch(query, train, out, 2);
  }
}
BENCHMARK(BM_BFMatcherKnn2_1000x1000)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();

#include "retrace/features/feature_extractor.h"

#include <chrono>

#include "retrace/features/integral_image.h"

namespace retrace {

Status FeatureExtractorOptions::Check() const {
  if (Status status = detector.Check(); !status.ok()) return status;
  if (Status status = descriptor.Check(); !status.ok()) return status;
  if (descriptor.steered && detector.upright) {
    return Status::InvalidArgument(
        "FeatureExtractorOptions: descriptor.steered needs oriented keypoints; set detector.upright = false");
  }
  return Status::Ok();
}

struct FeatureExtractor::Impl {
  FeatureExtractorOptions options;
  Status options_status;
  FastHessianDetector detector;
  BriefExtractor brief;
  IntegralImage integral;

  explicit Impl(const FeatureExtractorOptions& o)
      : options(o), options_status(o.Check()), detector(o.detector), brief(o.descriptor) {}
};

FeatureExtractor::FeatureExtractor(FeatureExtractorOptions options) : impl_(std::make_unique<Impl>(options)) {}
FeatureExtractor::~FeatureExtractor() = default;
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept = default;

const FeatureExtractorOptions& FeatureExtractor::options() const { return impl_->options; }

ExtractionStats FeatureExtractor::Extract(const cv::Mat& image, FeatureSet* features) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  ExtractionStats stats;
  features->clear();
  features->image_width = 0;
  features->image_height = 0;
  if (!impl_->options_status.ok()) {
    stats.status = impl_->options_status;
    return stats;
  }
  if (Status status = impl_->integral.Compute(image); !status.ok()) {
    stats.status = status.WithContext("feature extraction");
    return stats;
  }
  const auto integral_done = Clock::now();
  stats.integral_milliseconds = std::chrono::duration<double, std::milli>(integral_done - start).count();
  stats.detection = impl_->detector.Detect(impl_->integral, &features->keypoints);
  if (!stats.detection.status.ok()) {
    stats.status = stats.detection.status;
    return stats;
  }
  stats.description = impl_->brief.Compute(impl_->integral, &features->keypoints, &features->descriptors);
  if (!stats.description.status.ok()) {
    stats.status = stats.description.status;
    features->clear();
    return stats;
  }
  features->image_width = image.cols;
  features->image_height = image.rows;
  stats.total_milliseconds = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return stats;
}

}  // namespace retrace

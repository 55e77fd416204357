#pragma once

#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/features/brief.h"
#include "retrace/features/fast_hessian.h"
#include "retrace/features/keypoint.h"

namespace retrace {

// The features of one image: Fast-Hessian keypoints and their BRIEF-32
// descriptors, index for index (Section 3.2 of the seed paper).
struct FeatureSet {
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor> descriptors;
  int image_width = 0;
  int image_height = 0;

  std::size_t size() const { return keypoints.size(); }
  bool empty() const { return keypoints.empty(); }
  void clear() {
    keypoints.clear();
    descriptors.clear();
  }
};

struct FeatureExtractorOptions {
  FastHessianOptions detector;
  BriefOptions descriptor;
  // OK, or the first of the detector's and descriptor's complaints.
  Status Check() const;
};

struct ExtractionStats {
  Status status;
  DetectionStats detection;
  DescribeStats description;
  double integral_milliseconds = 0;
  double total_milliseconds = 0;
};

// Detect + describe with one shared integral image: what teach and repeat
// run on every frame. After the first frame of a size, Extract allocates
// nothing when the same FeatureSet is passed again. Not thread-safe.
class FeatureExtractor {
 public:
  explicit FeatureExtractor(FeatureExtractorOptions options = {});
  ~FeatureExtractor();
  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;

  const FeatureExtractorOptions& options() const;

  // Fills *features from an 8-bit grey/BGR/BGRA image. Keypoints too close
  // to the border for BRIEF are dropped (counted in description), so every
  // keypoint has a descriptor. On error *features is empty.
  ExtractionStats Extract(const cv::Mat& image, FeatureSet* features);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

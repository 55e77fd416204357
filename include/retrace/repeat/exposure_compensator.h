#pragma once

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

// A frame whose mean grey level differs from the keyframe it should look
// like by more than `tolerance` is scaled to match before features are
// extracted, the gain clamped to [1 / max_gain, max_gain]. The Hessian
// response grows with the square of the contrast, so a frame 25 % darker
// than at teach loses almost half its response and many of its features at
// the same threshold; BRIEF itself does not mind a gain.
struct ExposureOptions {
  bool enabled = true;
  double tolerance = 0.05;
  double max_gain = 2.0;
  Status Check() const;
};

class ExposureCompensator {
 public:
  explicit ExposureCompensator(ExposureOptions options = {}) : options_(options) {}
  // `image` (8-bit grey), or it scaled towards `reference_mean` into this
  // object's buffer (valid until the next call). A reference <= 0 (unknown)
  // or a black frame leaves the image as it is. *gain is what was applied.
  const cv::Mat& Apply(const cv::Mat& image, double reference_mean, double* gain);

 private:
  ExposureOptions options_;
  cv::Mat compensated_;
};

}  // namespace retrace

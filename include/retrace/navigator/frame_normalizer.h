#pragma once

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

// How a live frame of another size is brought to the route's camera size.
// Features are compared in the taught image's pixels, and the funnel lane's
// gamma (Eq. 13, 16) assumes the same degrees per pixel in both axes, so
// the frame is scaled uniformly; where the aspect ratios differ, the axis
// that is not matched is centre-cropped, or padded by repeating its edge
// rows or columns (a replicated edge has no 2-D structure, so it adds no
// Fast-Hessian keypoints). The paper flew one camera mode and says
// nothing; a camera's 16:9 mode usually reads fewer rows of a 4:3 sensor
// with the same horizontal view, hence the default.
enum class FrameFit {
  kMatchWidth,   // same horizontal view: scale to the route's width
  kMatchHeight,  // same vertical view: scale to the route's height
  kStretch,      // scale each axis on its own (the views differ in shape)
};
// "match-width", "match-height", "stretch".
const char* FrameFitName(FrameFit fit);
bool ParseFrameFit(const char* name, FrameFit* fit);

struct FrameNormalizerOptions {
  FrameFit fit = FrameFit::kMatchWidth;
  // A frame whose scaled image covers less than this fraction of the
  // route's other axis is refused: with most of the view made up, the
  // route's keyframes no longer look like it.
  double min_coverage = 0.5;
  Status Check() const;
};

// Grey, then the route's camera size. Valid C++17. Reuses its buffers: a
// warm frame of a steady size allocates nothing.
class FrameNormalizer {
 public:
  explicit FrameNormalizer(FrameNormalizerOptions options = {}) : options_(options) {}

  // `image` is 8-bit grey, BGR or BGRA. *out is a view of `image` when it is
  // already grey and of the right size, else of this object's buffers: valid
  // until the next call.
  Status Normalize(const cv::Mat& image, int width, int height, cv::Mat* out);
  const FrameNormalizerOptions& options() const { return options_; }

 private:
  FrameNormalizerOptions options_;
  cv::Mat grey_, scaled_, fitted_;
};

}  // namespace retrace

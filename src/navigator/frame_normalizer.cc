#include "retrace/navigator/frame_normalizer.h"

#include <cmath>
#include <cstring>
#include <string>

#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"

namespace retrace {
namespace {

std::string SizeText(int width, int height) { return std::to_string(width) + "x" + std::to_string(height); }

// Area averaging when shrinking (no aliasing), bilinear when enlarging.
void Resize(const cv::Mat& from, cv::Size to, cv::Mat* out) {
  cv::resize(from, *out, to, 0, 0, from.cols > to.width ? cv::INTER_AREA : cv::INTER_LINEAR);
}

}  // namespace

const char* FrameFitName(FrameFit fit) {
  switch (fit) {
    case FrameFit::kMatchWidth: return "match-width";
    case FrameFit::kMatchHeight: return "match-height";
    case FrameFit::kStretch: return "stretch";
  }
  return "unknown";
}

bool ParseFrameFit(const char* name, FrameFit* fit) {
  for (FrameFit f : {FrameFit::kMatchWidth, FrameFit::kMatchHeight, FrameFit::kStretch}) {
    if (std::strcmp(name, FrameFitName(f)) == 0) {
      *fit = f;
      return true;
    }
  }
  return false;
}

Status FrameNormalizerOptions::Check() const {
  if (!(min_coverage > 0 && min_coverage <= 1)) {
    return Status::InvalidArgument("frame normalizer: min_coverage must be in (0, 1], got " +
                                   std::to_string(min_coverage));
  }
  return Status::Ok();
}

Status FrameNormalizer::Normalize(const cv::Mat& image, int width, int height, cv::Mat* out) {
  *out = cv::Mat();
  Status status = CheckImage8U(image, 1, 1, "camera frame");
  if (!status.ok()) return status;
  if (width < 1 || height < 1) return Status::InvalidArgument("frame normalizer: no target size");
  const cv::Mat& grey = AsGray8(image, &grey_);
  if (grey.cols == width && grey.rows == height) {
    *out = grey;
    return Status::Ok();
  }
  if (options_.fit == FrameFit::kStretch) {
    Resize(grey, {width, height}, &scaled_);
    *out = scaled_;
    return Status::Ok();
  }
  // Scale so the matched axis agrees; the other axis then spans `other`
  // pixels of the route's frame (`wanted`).
  const bool by_width = options_.fit == FrameFit::kMatchWidth;
  const double scale = by_width ? static_cast<double>(width) / grey.cols : static_cast<double>(height) / grey.rows;
  const int wanted = by_width ? height : width;
  const int other = static_cast<int>(std::lround((by_width ? grey.rows : grey.cols) * scale));
  if (other < options_.min_coverage * wanted || other < 1) {
    return Status::InvalidArgument("a camera frame of " + SizeText(grey.cols, grey.rows) + " fitted to the route's " +
                                   SizeText(width, height) + " (" + FrameFitName(options_.fit) + ") would cover " +
                                   std::to_string(100 * other / wanted) +
                                   " % of the route's view; use a camera mode nearer the route's shape");
  }
  if (other >= wanted) {
    // Crop first, in the source's pixels: scaling fewer pixels is cheaper.
    const int source_wanted = std::max(1, static_cast<int>(std::lround(wanted / scale)));
    const int source_other = by_width ? grey.rows : grey.cols;
    const int first = (source_other - std::min(source_wanted, source_other)) / 2;
    const int length = std::min(source_wanted, source_other);
    const cv::Mat cropped = by_width ? grey.rowRange(first, first + length) : grey.colRange(first, first + length);
    Resize(cropped, {width, height}, &scaled_);
    *out = scaled_;
    return Status::Ok();
  }
  const cv::Size scaled_size = by_width ? cv::Size(width, other) : cv::Size(other, height);
  Resize(grey, scaled_size, &scaled_);
  const int before = (wanted - other) / 2, after = wanted - other - before;
  if (by_width) {
    cv::copyMakeBorder(scaled_, fitted_, before, after, 0, 0, cv::BORDER_REPLICATE);
  } else {
    cv::copyMakeBorder(scaled_, fitted_, 0, 0, before, after, cv::BORDER_REPLICATE);
  }
  *out = fitted_;
  return Status::Ok();
}

}  // namespace retrace

#include "src/route/brightness.h"

#include <opencv2/core.hpp>

#include "retrace/core/jpeg.h"

namespace retrace::internal {

bool ThumbnailMeanIntensity(const std::vector<std::uint8_t>& jpeg, double* mean) {
  cv::Mat thumbnail;
  if (jpeg.empty() || !DecodeJpeg(jpeg, &thumbnail).ok()) return false;
  *mean = cv::mean(thumbnail)[0];
  return true;
}

}  // namespace retrace::internal

#include "src/route/brightness.h"

#include <opencv2/core.hpp>

#include "retrace/core/image.h"
#include "retrace/core/jpeg.h"

namespace retrace::internal {

bool ThumbnailBrightness(const std::vector<std::uint8_t>& jpeg, std::int64_t max_pixels, double* mean, double* ground) {
  cv::Mat thumbnail;
  if (jpeg.empty() || !DecodeJpeg(jpeg, &thumbnail, true, max_pixels).ok()) return false;
  *mean = cv::mean(thumbnail)[0];
  *ground = GroundIntensity(thumbnail);
  return true;
}

}  // namespace retrace::internal

#include "retrace/repeat/exposure_compensator.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

namespace retrace {

Status ExposureOptions::Check() const {
  if (!(tolerance >= 0) || !(max_gain >= 1)) {
    return Status::InvalidArgument("exposure: tolerance must be >= 0 and max_gain >= 1");
  }
  return Status::Ok();
}

const cv::Mat& ExposureCompensator::Apply(const cv::Mat& image, double reference_mean, double* gain) {
  *gain = 1;
  if (!options_.enabled) return image;
  const double mean = cv::mean(image)[0];
  if (!(reference_mean > 0) || !(mean > 0)) return image;
  const double ratio = reference_mean / mean;
  if (std::abs(ratio - 1) <= options_.tolerance) return image;
  *gain = std::clamp(ratio, 1 / options_.max_gain, options_.max_gain);
  image.convertTo(compensated_, CV_8U, *gain);
  return compensated_;
}

}  // namespace retrace

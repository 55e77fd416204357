#include "retrace/repeat/exposure_compensator.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"

namespace retrace {

const char* ExposureRegionName(ExposureRegion region) {
  return region == ExposureRegion::kGround ? "ground" : "whole-frame";
}

Status ExposureOptions::Check() const {
  if (!(tolerance >= 0) || !(max_gain >= 1)) {
    return Status::InvalidArgument("exposure: tolerance must be >= 0 and max_gain >= 1");
  }
  if (!(equalize_below >= 0 && equalize_below <= 10)) {
    return Status::InvalidArgument("exposure: equalize_below must be a fraction of the keyframe's features, 0 to 10");
  }
  if (!(equalize_clip_limit > 0 && equalize_clip_limit <= 100) || equalize_tiles < 1 || equalize_tiles > 64) {
    return Status::InvalidArgument("exposure: equalize_clip_limit must be in (0, 100] and equalize_tiles 1 to 64");
  }
  return Status::Ok();
}

const cv::Mat& ExposureCompensator::Apply(const cv::Mat& image, const ExposureReference& reference, double* gain) {
  *gain = 1;
  if (!options_.enabled) return image;
  // The whole frame says whether the light has changed: in the teach's
  // light its mean stays within the tolerance while the ground half's
  // swings with what is in front (0.78-1.67 on a drawn route), and a gain
  // there only perturbs the flight. The ground says by how much.
  const double mean = cv::mean(image)[0];
  if (!(reference.mean_intensity > 0) || !(mean > 0)) return image;
  double ratio = reference.mean_intensity / mean;
  if (std::abs(ratio - 1) <= options_.tolerance) return image;
  if (options_.region == ExposureRegion::kGround && reference.ground_intensity > 0) {
    const double ground = GroundIntensity(image);
    if (!(ground > 0)) return image;
    ratio = reference.ground_intensity / ground;
  }
  *gain = std::clamp(ratio, 1 / options_.max_gain, options_.max_gain);
  image.convertTo(compensated_, CV_8U, *gain);
  return compensated_;
}

bool ExposureCompensator::Starved(int features, const ExposureReference& reference) const {
  if (!options_.enabled || !(options_.equalize_below > 0)) return false;
  return reference.starved_light || (reference.features > 0 && features < options_.equalize_below * reference.features);
}

const cv::Mat& ExposureCompensator::Equalize(const cv::Mat& image) {
  // A CLAHE object keeps buffers: one per call keeps copies of this
  // object (one per thread that prepares frames) apart, and only starved
  // frames pay for it.
  cv::createCLAHE(options_.equalize_clip_limit, {options_.equalize_tiles, options_.equalize_tiles})
      ->apply(image, equalized_);
  return equalized_;
}

}  // namespace retrace

#include "retrace/heading/image_shift.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"
#include "retrace/heading/heading_cue.h"
#include "src/heading/cue_internal.h"

namespace retrace {

double ShiftCurve::At(double shift) const {
  if (dx.empty() || shift < dx.front() || shift > dx.back()) return 0;
  const auto upper = std::lower_bound(dx.begin(), dx.end(), shift);
  const auto k = static_cast<std::size_t>(upper - dx.begin());
  double value = score[k];
  if (k > 0 && dx[k] != shift) {
    const double t = (shift - dx[k - 1]) / (dx[k] - dx[k - 1]);
    value = score[k - 1] + t * (score[k] - score[k - 1]);
  }
  return std::max(0.0, value);
}

double ShiftCurve::Peak() const {
  if (dx.empty()) return std::numeric_limits<double>::quiet_NaN();
  return dx[static_cast<std::size_t>(std::max_element(score.begin(), score.end()) - score.begin())];
}

Status ImageShiftOptions::Check() const {
  if (!(scale > 0 && scale <= 1) || !(template_width > 0 && template_width < 1) ||
      !(template_height > 0 && template_height <= 1) || !(sky_weight >= 0) ||
      !(sky_top_fraction > 0 && sky_top_fraction <= 1) || !(sky_max_deviation > 0)) {
    return Status::InvalidArgument(
        "image shift: scale must be in (0, 1], template_width in (0, 1), "
        "template_height in (0, 1], sky_weight >= 0, sky_top_fraction in (0, 1], "
        "sky_max_deviation > 0");
  }
  if (!(ncc_weight >= 0) || !(orientation_weight >= 0) || !(ncc_weight + orientation_weight + sky_weight > 0)) {
    return Status::InvalidArgument(
        "image shift: ncc_weight, orientation_weight and sky_weight must be >= 0 "
        "and not all 0 (the cue would say nothing)");
  }
  if (!(orientation_scale > 0 && orientation_scale <= 1) || orientation_cell < 2 || orientation_stride < 1 ||
      orientation_cell % orientation_stride != 0 || orientation_bins < 2 || !(orientation_vertical_range >= 0)) {
    return Status::InvalidArgument(
        "image shift: orientation_scale must be in (0, 1], orientation_cell >= 2 and a "
        "multiple of orientation_stride >= 1, orientation_bins >= 2, "
        "orientation_vertical_range >= 0");
  }
  return Status::Ok();
}

std::vector<double> SkyColumnProfile(const cv::Mat& gray, const ImageShiftOptions& options) {
  std::vector<double> profile(static_cast<std::size_t>(gray.cols), 0.0);
  const int rows = static_cast<int>(gray.rows * options.sky_top_fraction);
  if (rows <= 0) return profile;
  cv::Mat top, mean, mean_of_squares;
  gray.rowRange(0, rows).convertTo(top, CV_32F);
  cv::blur(top, mean, {5, 5});
  cv::blur(top.mul(top), mean_of_squares, {5, 5});
  const double max_variance = options.sky_max_deviation * options.sky_max_deviation;
  for (int y = 0; y < rows; ++y) {
    const float* value = top.ptr<float>(y);
    const float* m = mean.ptr<float>(y);
    const float* m2 = mean_of_squares.ptr<float>(y);
    for (int x = 0; x < gray.cols; ++x) {
      const double variance = static_cast<double>(m2[x]) - static_cast<double>(m[x]) * m[x];
      if (value[x] >= options.sky_min_brightness && variance < max_variance) profile[x] += 1;
    }
  }
  return profile;
}

namespace {

std::string SizeText(const cv::Mat& image) { return std::to_string(image.cols) + "x" + std::to_string(image.rows); }

}  // namespace

Status ComputeShiftCurve(const cv::Mat& a, const cv::Mat& b, const ImageShiftOptions& options, ShiftCurve* out) {
  out->dx.clear();
  out->score.clear();
  if (Status status = options.Check(); !status.ok()) return status;
  if (Status status = CheckImage8U(a, 1, 1); !status.ok()) return status.WithContext("image shift");
  if (Status status = CheckImage8U(b, 1, 1); !status.ok()) return status.WithContext("image shift");
  if (a.size() != b.size()) {
    return Status::InvalidArgument("image shift: the images differ in size (" + SizeText(a) + " vs " + SizeText(b) +
                                   ")");
  }
  ImageCue cue_a, cue_b;
  ImageCueScratch scratch_a, scratch_b;
  if (Status status = internal::MakeCueOfAnyImage(a, options, &cue_a, &scratch_a); !status.ok()) return status;
  if (Status status = internal::MakeCueOfAnyImage(b, options, &cue_b, &scratch_b); !status.ok()) return status;
  const cv::Mat &small_a = scratch_a.small, &small_b = scratch_b.small;
  *out = internal::TemplateShifts(cue_b.small_width, cue_b.small_height, options);
  if (options.ncc_weight > 0) {
    const int width = static_cast<int>(small_b.cols * options.template_width);
    const int height = static_cast<int>(small_b.rows * options.template_height);
    const cv::Rect centre((small_b.cols - width) / 2, (small_b.rows - height) / 2, width, height);
    cv::Mat correlation;
    cv::matchTemplate(small_a, small_b(centre), correlation, cv::TM_CCOEFF_NORMED);
    // Column c places the template's left edge at x = c in a: shift k of
    // the ascending dx is column cols - 1 - k.
    for (std::size_t k = 0; k < out->dx.size(); ++k) {
      const int c = correlation.cols - 1 - static_cast<int>(k);
      double best = 0;
      for (int r = 0; r < correlation.rows; ++r)
        best = std::max(best, static_cast<double>(correlation.at<float>(r, c)));
      out->score[k] = options.ncc_weight * (std::isfinite(best) ? best : 0.0);
    }
  }
  return internal::AddCueTerms(cue_a, cue_b, options, out);
}

}  // namespace retrace

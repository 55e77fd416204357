#include "retrace/heading/image_shift.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include <opencv2/imgproc.hpp>

#include "retrace/heading/orientation_shift.h"
#include "retrace/core/image.h"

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
    return Status::InvalidArgument("image shift: scale must be in (0, 1], template_width in (0, 1), "
                                   "template_height in (0, 1], sky_weight >= 0, sky_top_fraction in (0, 1], "
                                   "sky_max_deviation > 0");
  }
  if (!(ncc_weight >= 0) || !(orientation_weight >= 0) || !(ncc_weight + orientation_weight + sky_weight > 0)) {
    return Status::InvalidArgument("image shift: ncc_weight, orientation_weight and sky_weight must be >= 0 "
                                   "and not all 0 (the cue would say nothing)");
  }
  if (!(orientation_scale > 0 && orientation_scale <= 1) || orientation_cell < 2 || orientation_stride < 1 ||
      orientation_cell % orientation_stride != 0 || orientation_bins < 2 || !(orientation_vertical_range >= 0)) {
    return Status::InvalidArgument("image shift: orientation_scale must be in (0, 1], orientation_cell >= 2 and a "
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

// Shortest decimal form ("0.25", not "0.250000").
std::string Number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// Pearson correlation of b's profile with a's moved by `shift` columns, over
// their overlap; 0 when that is under half the width or either is flat (no
// sky, or sky everywhere: no evidence either way).
double ProfileCorrelation(const std::vector<double>& a, const std::vector<double>& b, int shift) {
  const int width = static_cast<int>(a.size());
  double sa = 0, sb = 0, sab = 0, saa = 0, sbb = 0;
  int n = 0;
  for (int x = std::max(0, shift); x < std::min(width, width + shift); ++x) {
    const double u = a[static_cast<std::size_t>(x - shift)], v = b[static_cast<std::size_t>(x)];
    sa += u;
    sb += v;
    sab += u * v;
    saa += u * u;
    sbb += v * v;
    ++n;
  }
  if (2 * n < width) return 0;
  const double covariance = sab - sa * sb / n, va = saa - sa * sa / n, vb = sbb - sb * sb / n;
  return va > 1e-9 && vb > 1e-9 ? covariance / std::sqrt(va * vb) : 0;
}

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
  cv::Mat buffer_a, buffer_b, small_a, small_b;
  const cv::Mat& gray_a = AsGray8(a, &buffer_a);
  const cv::Mat& gray_b = AsGray8(b, &buffer_b);
  cv::resize(gray_a, small_a, {}, options.scale, options.scale, cv::INTER_AREA);
  cv::resize(gray_b, small_b, {}, options.scale, options.scale, cv::INTER_AREA);
  const int width = static_cast<int>(small_b.cols * options.template_width);
  const int height = static_cast<int>(small_b.rows * options.template_height);
  if (width < 4 || height < 4) {
    return Status::InvalidArgument("image shift: " + SizeText(a) + " is too small for a template at scale " +
                                   Number(options.scale));
  }
  const cv::Rect centre((small_b.cols - width) / 2, (small_b.rows - height) / 2, width, height);
  // The template's placements give every term its grid of shifts, whether
  // or not its NCC is wanted.
  cv::Mat correlation;
  if (options.ncc_weight > 0) cv::matchTemplate(small_a, small_b(centre), correlation, cv::TM_CCOEFF_NORMED);
  // Column c places the template's left edge at x = c in a: the scene
  // moved by centre.x - c (scaled) from a to b. Ascending dx = descending c.
  for (int c = small_a.cols - width; c >= 0; --c) {
    double best = 0;
    for (int r = 0; r < correlation.rows; ++r) best = std::max(best, static_cast<double>(correlation.at<float>(r, c)));
    out->dx.push_back((centre.x - c) / options.scale);
    out->score.push_back(options.ncc_weight * (std::isfinite(best) ? best : 0.0));
  }
  if (options.orientation_weight > 0) {
    cv::Mat half_a, half_b;
    cv::resize(gray_a, half_a, {}, options.orientation_scale, options.orientation_scale, cv::INTER_AREA);
    cv::resize(gray_b, half_b, {}, options.orientation_scale, options.orientation_scale, cv::INTER_AREA);
    const ShiftCurve orientation = OrientationShiftCurve(ComputeOrientationGrid(half_a, options),
                                                         ComputeOrientationGrid(half_b, options), options);
    if (orientation.empty()) {
      return Status::InvalidArgument("image shift: " + SizeText(a) + " is too small for orientation cells of " +
                                     std::to_string(options.orientation_cell) + " px at scale " +
                                     Number(options.orientation_scale));
    }
    for (std::size_t k = 0; k < out->dx.size(); ++k) out->score[k] += options.orientation_weight * orientation.At(out->dx[k]);
  }
  if (options.sky_weight > 0) {
    const std::vector<double> sky_a = SkyColumnProfile(small_a, options), sky_b = SkyColumnProfile(small_b, options);
    for (std::size_t k = 0; k < out->dx.size(); ++k) {
      const int shift = static_cast<int>(std::lround(out->dx[k] * options.scale));
      out->score[k] += options.sky_weight * std::max(0.0, ProfileCorrelation(sky_a, sky_b, shift));
    }
  }
  return Status::Ok();
}

}  // namespace retrace

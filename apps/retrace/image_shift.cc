#include "apps/retrace/image_shift.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"

namespace retrace::cli {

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

Status ComputeShiftCurve(const cv::Mat& a, const cv::Mat& b, const ImageShiftOptions& options, ShiftCurve* out) {
  out->dx.clear();
  out->score.clear();
  if (!(options.scale > 0 && options.scale <= 1) || !(options.template_width > 0 && options.template_width < 1) ||
      !(options.template_height > 0 && options.template_height <= 1)) {
    return Status::InvalidArgument("image shift: scale must be in (0, 1], template_width in (0, 1), "
                                   "template_height in (0, 1]");
  }
  if (Status status = CheckImage8U(a, 1, 1); !status.ok()) return status.WithContext("image shift");
  if (Status status = CheckImage8U(b, 1, 1); !status.ok()) return status.WithContext("image shift");
  if (a.size() != b.size()) {
    return Status::InvalidArgument(fmt::format("image shift: the images differ in size ({}x{} vs {}x{})", a.cols,
                                               a.rows, b.cols, b.rows));
  }
  cv::Mat gray_a, gray_b, small_a, small_b;
  cv::resize(AsGray8(a, &gray_a), small_a, {}, options.scale, options.scale, cv::INTER_AREA);
  cv::resize(AsGray8(b, &gray_b), small_b, {}, options.scale, options.scale, cv::INTER_AREA);
  const int width = static_cast<int>(small_b.cols * options.template_width);
  const int height = static_cast<int>(small_b.rows * options.template_height);
  if (width < 4 || height < 4) {
    return Status::InvalidArgument(fmt::format("image shift: {}x{} is too small for a template at scale {}", a.cols,
                                               a.rows, options.scale));
  }
  const cv::Rect centre((small_b.cols - width) / 2, (small_b.rows - height) / 2, width, height);
  cv::Mat correlation;
  cv::matchTemplate(small_a, small_b(centre), correlation, cv::TM_CCOEFF_NORMED);
  // Column c places the template's left edge at x = c in a: the scene
  // moved by centre.x - c (scaled) from a to b. Ascending dx = descending c.
  for (int c = correlation.cols - 1; c >= 0; --c) {
    double best = -1;
    for (int r = 0; r < correlation.rows; ++r) best = std::max(best, static_cast<double>(correlation.at<float>(r, c)));
    out->dx.push_back((centre.x - c) / options.scale);
    out->score.push_back(std::isfinite(best) ? best : 0.0);
  }
  return Status::Ok();
}

}  // namespace retrace::cli

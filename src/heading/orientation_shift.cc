#include "retrace/heading/orientation_shift.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

namespace retrace {

namespace {

// One row's votes: for each pixel its lower bin (of the two its unsigned
// orientation lies between), the bin above, and the magnitude split
// between them linearly. Separate from the scatter into histograms so that
// the compiler can vectorize this part (it is most of a frame's cue), in
// float: cv::cartToPolar's angles are only float-accurate anyway.
void ComputeRowVotes(const float* magnitude, const float* angle, int width, int bins, OrientationScratch* scratch) {
  scratch->low_bin.resize(width);
  scratch->high_bin.resize(width);
  scratch->low_weight.resize(width);
  scratch->high_weight.resize(width);
  int* low = scratch->low_bin.data();
  int* high = scratch->high_bin.data();
  float* low_weight = scratch->low_weight.data();
  float* high_weight = scratch->high_weight.data();
  const float pi = std::numbers::pi_v<float>, bins_per_radian = static_cast<float>(bins) / pi;
  for (int x = 0; x < width; ++x) {
    // Unsigned: a bright-to-dark edge and a dark-to-bright one are one
    // bin. Twice, as a float angle can round up to 2 pi.
    float a = angle[x];
    a -= a >= pi ? pi : 0.0f;
    a -= a >= pi ? pi : 0.0f;
    // In bin widths from the first bin's centre, >= -0.5: truncating
    // position + 1 is flooring it.
    const float position = a * bins_per_radian - 0.5f;
    const int below = static_cast<int>(position + 1.0f) - 1;
    float t = position - static_cast<float>(below);
    t = t < 0.0f ? 0.0f : t;
    t = t > 1.0f ? 1.0f : t;
    // A flat pixel votes nothing.
    const float v = magnitude[x] < 1e-3f ? 0.0f : magnitude[x];
    const int above = below + 1;
    low[x] = below + (below < 0 ? bins : 0);
    high[x] = above - (above >= bins ? bins : 0);
    low_weight[x] = v * (1 - t);
    high_weight[x] = v * t;
  }
}

}  // namespace

// Our own cells rather than cv::HOGDescriptor: its blocks concatenate four
// cells each (36 values at every block position, four times the work of the
// correlation below), and with them the fused heading scored 6.3-6.6 %
// instead of 4.5-6.2 % on stromovka (image weights 4-6, sky 0.17-0.25).
OrientationGrid ComputeOrientationGrid(const cv::Mat& gray, const ImageShiftOptions& options) {
  OrientationScratch scratch;
  return ComputeOrientationGrid(gray, options, &scratch);
}

OrientationGrid ComputeOrientationGrid(const cv::Mat& gray, const ImageShiftOptions& options,
                                       OrientationScratch* scratch) {
  const int bins = options.orientation_bins, cell = options.orientation_cell, stride = options.orientation_stride;
  OrientationGrid grid;
  if (gray.empty() || gray.cols < cell || gray.rows < cell) return grid;
  cv::Mat &image = scratch->image, &gx = scratch->gx, &gy = scratch->gy;
  cv::Mat &magnitude = scratch->magnitude, &angle = scratch->angle;
  gray.convertTo(image, CV_32F);
  // The centred [-1 0 1] derivative, unsmoothed: Dalal and Triggs found any
  // smoothing before it costs detection rate.
  cv::Sobel(image, gx, CV_32F, 1, 0, 1);
  cv::Sobel(image, gy, CV_32F, 0, 1, 1);
  cv::cartToPolar(gx, gy, magnitude, angle);
  // Votes go straight into stride x stride blocks (one histogram per
  // block, not a full-size plane per bin: those cost more in page faults
  // than everything else here), and a cell is the sum of its m x m blocks.
  const int m = cell / stride;
  const int rows = (image.rows - cell) / stride + 1, cols = (image.cols - cell) / stride + 1;
  const int block_rows = rows + m - 1, block_cols = cols + m - 1;
  std::vector<float>& blocks = scratch->blocks;
  blocks.assign(static_cast<std::size_t>(block_rows) * block_cols * bins, 0.0f);
  for (int y = 0; y < block_rows * stride; ++y) {
    const int width = block_cols * stride;
    ComputeRowVotes(magnitude.ptr<float>(y), angle.ptr<float>(y), width, bins, scratch);
    float* block_row = &blocks[static_cast<std::size_t>(y / stride) * block_cols * bins];
    for (int x = 0; x < width; ++x) {
      float* histogram = block_row + static_cast<std::size_t>(x / stride) * bins;
      histogram[scratch->low_bin[x]] += scratch->low_weight[x];
      histogram[scratch->high_bin[x]] += scratch->high_weight[x];
    }
  }
  cv::Mat& energy = scratch->energy;
  energy.create(rows, cols, CV_32F);
  energy.setTo(0);
  for (int k = 0; k < bins; ++k) {
    cv::Mat cells = cv::Mat::zeros(rows, cols, CV_32F);
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        float sum = 0;
        for (int i = 0; i < m; ++i) {
          for (int j = 0; j < m; ++j)
            sum += blocks[(static_cast<std::size_t>(r + i) * block_cols + (c + j)) * bins + k];
        }
        cells.at<float>(r, c) = sum;
      }
    }
    energy += cells.mul(cells);
    grid.bins.push_back(cells);
  }
  // The energy of the 3 x 3 cells around each (their neighbours one cell
  // width away), zero beyond the border.
  cv::Mat neighbourhood = cv::Mat::zeros(2 * m + 1, 2 * m + 1, CV_32F);
  for (int r = 0; r <= 2 * m; r += m) {
    for (int c = 0; c <= 2 * m; c += m) neighbourhood.at<float>(r, c) = 1;
  }
  cv::Mat &block_energy = scratch->block_energy, &norm = scratch->norm;
  cv::filter2D(energy, block_energy, -1, neighbourhood, {-1, -1}, 0, cv::BORDER_CONSTANT);
  const double floor = 0.01 * cell * cell * 255;
  cv::sqrt((block_energy + floor) * (4.0 / 9.0), norm);
  for (cv::Mat& cells : grid.bins) cv::divide(cells, norm, cells);
  return grid;
}

ShiftCurve OrientationShiftCurve(const OrientationGrid& a, const OrientationGrid& b, const ImageShiftOptions& options) {
  ShiftCurve out;
  if (a.bins.size() != b.bins.size() || a.bins.empty() || a.rows() != b.rows() || a.cols() != b.cols()) return out;
  const int width = static_cast<int>(b.cols() * options.template_width);
  const int height = static_cast<int>(b.rows() * options.template_height);
  if (width < 1 || height < 1) return out;
  const int x0 = (b.cols() - width) / 2, y0 = (b.rows() - height) / 2;
  const int vertical = std::min(y0, static_cast<int>(options.orientation_vertical_range * options.orientation_scale /
                                                     options.orientation_stride));
  const cv::Rect centre(x0, y0, width, height);
  const cv::Rect band(0, y0 - vertical, a.cols(), height + 2 * vertical);
  // Pearson over the stacked cells and bins: the window's dot product with
  // the template, and its sum and sum of squares, each summed over bins.
  cv::Mat dot, sum_a = cv::Mat::zeros(band.size(), CV_32F), squares_a = cv::Mat::zeros(band.size(), CV_32F);
  double sum_t = 0, squares_t = 0;
  for (std::size_t k = 0; k < a.bins.size(); ++k) {
    const cv::Mat search = a.bins[k](band), tmpl = b.bins[k](centre);
    cv::Mat product;
    cv::matchTemplate(search, tmpl, product, cv::TM_CCORR);
    dot = dot.empty() ? product : dot + product;
    sum_a += search;
    squares_a += search.mul(search);
    sum_t += cv::sum(tmpl)[0];
    squares_t += tmpl.dot(tmpl);
  }
  const cv::Mat ones = cv::Mat::ones(height, width, CV_32F);
  cv::Mat window_sum, window_squares;
  cv::matchTemplate(sum_a, ones, window_sum, cv::TM_CCORR);
  cv::matchTemplate(squares_a, ones, window_squares, cv::TM_CCORR);
  const double n = static_cast<double>(width) * height * static_cast<double>(a.bins.size());
  const double variance_t = squares_t - sum_t * sum_t / n;
  // Column c places the template's left edge at cell c of a: the scene
  // moved by x0 - c cells from a to b. Ascending dx = descending c.
  for (int c = dot.cols - 1; c >= 0; --c) {
    double best = -1;
    for (int r = 0; r < dot.rows; ++r) {
      const double s = window_sum.at<float>(r, c);
      const double covariance = dot.at<float>(r, c) - s * sum_t / n;
      const double variance_a = window_squares.at<float>(r, c) - s * s / n;
      if (variance_a > 1e-12 && variance_t > 1e-12)
        best = std::max(best, covariance / std::sqrt(variance_a * variance_t));
    }
    out.dx.push_back((x0 - c) * options.orientation_stride / options.orientation_scale);
    out.score.push_back(best);
  }
  return out;
}

}  // namespace retrace

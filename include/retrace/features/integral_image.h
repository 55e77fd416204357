#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

// Summed-area table of an 8-bit grey image: entry (y, x) is the sum of all
// pixels above and left of pixel (y, x), so it has one more row and column
// than the image. Box sums are differences of four entries taken modulo
// 2^32, which stays exact even where an entry wraps, as long as the box
// itself sums to less than 2^32 (any box of a 16-Mpx image).
//
// The Fast-Hessian detector and BRIEF both read it; FeatureExtractor computes
// it once per frame for both. Memory is reused across frames of one size.
class IntegralImage {
 public:
  // Computes the table of `image` (8-bit, 1/3/4 channels; colour is converted
  // to grey first). InvalidArgument for anything else.
  Status Compute(const cv::Mat& image);

  int width() const { return width_; }    // of the source image
  int height() const { return height_; }  // of the source image
  bool empty() const { return width_ == 0; }
  // Distance between rows, in entries (>= width() + 1).
  std::size_t stride() const { return stride_; }
  const std::int32_t* data() const { return data_.data(); }
  const std::int32_t* row(int y) const { return data_.data() + static_cast<std::size_t>(y) * stride_; }

  // Sum of pixels x in [x0, x1), y in [y0, y1); needs 0 <= x0 <= x1 <= width(),
  // 0 <= y0 <= y1 <= height().
  std::uint32_t BoxSum(int x0, int y0, int x1, int y1) const {
    const auto* top = reinterpret_cast<const std::uint32_t*>(row(y0));
    const auto* bottom = reinterpret_cast<const std::uint32_t*>(row(y1));
    return bottom[x1] - bottom[x0] - top[x1] + top[x0];
  }

 private:
  int width_ = 0;
  int height_ = 0;
  std::size_t stride_ = 0;
  std::vector<std::int32_t> data_;
  cv::Mat gray_buffer_;
};

}  // namespace retrace

#include "retrace/features/integral_image.h"

#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"

namespace retrace {

Status IntegralImage::Compute(const cv::Mat& image) {
  if (Status status = CheckImage8U(image, 1, 1); !status.ok()) return status;
  const cv::Mat& gray = AsGray8(image, &gray_buffer_);
  width_ = gray.cols;
  height_ = gray.rows;
  // Rows start on 64-byte boundaries relative to the buffer so that SIMD
  // loads of one row never straddle more cache lines than they must.
  stride_ = (static_cast<std::size_t>(width_) + 1 + 15) & ~std::size_t{15};
  data_.resize(stride_ * (static_cast<std::size_t>(height_) + 1));
  // OpenCV's integral is SIMD-optimised; handing it a header over our own
  // buffer makes it write there (create() is a no-op when size and type
  // match), so there is no copy and no allocation once warm. Its int32
  // accumulation wraps past 2^31 for very large bright images, which the
  // modular BoxSum absorbs.
  cv::Mat table(height_ + 1, width_ + 1, CV_32S, data_.data(), stride_ * sizeof(std::int32_t));
  cv::integral(gray, table, CV_32S);
  return Status::Ok();
}

}  // namespace retrace

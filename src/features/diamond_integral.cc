#include "src/features/diamond_integral.h"

namespace retrace {

void DiamondIntegral::Compute(const cv::Mat& gray) {
  width_ = gray.cols;
  height_ = gray.rows;
  stride_ = static_cast<std::size_t>(width_) + 3;
  const std::size_t size = stride_ * (static_cast<std::size_t>(height_) + 1);
  anti_.assign(size, 0);
  diag_.assign(size, 0);
  std::vector<std::uint32_t> prefix(static_cast<std::size_t>(width_) + 2);
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* pixels = gray.ptr<std::uint8_t>(y);
    prefix[0] = 0;
    for (int x = 0; x < width_; ++x) prefix[x + 1] = prefix[x] + pixels[x];
    // R(width + 1, y) only ever appears on both sides of a difference.
    prefix[width_ + 1] = prefix[width_];
    std::uint32_t* anti = anti_.data() + Offset(y);
    std::uint32_t* diag = diag_.data() + Offset(y);
    const std::uint32_t* anti_above = anti_.data() + Offset(y - 1);
    const std::uint32_t* diag_above = diag_.data() + Offset(y - 1);
    // The column x = -1 stays zero: R(-1, y) = 0 and nothing lies left of
    // it. Anti(width + 2, .) is outside the table and counts as zero.
    for (int x = 0; x <= width_ + 1; ++x) {
      anti[x] = prefix[x] + (x <= width_ ? anti_above[x + 1] : 0u);
      diag[x] = prefix[x] + diag_above[x - 1];
    }
  }
}

}  // namespace retrace

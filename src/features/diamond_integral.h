#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace retrace {

// Sums over diamonds |x - cx| + |y - cy| <= m in O(1): the 45-degree squares
// of the STAR detector's filters. OpenCV's tilted integral gives sums over
// triangles whose apex sits on the pixel grid, and a lattice diamond is not
// an exact combination of those (its rows have odd widths on both halves),
// so this keeps its own tables: cumulative sums of row prefixes along the
// two diagonals. A diamond's row ends lie on four diagonal segments, each
// the difference of two table entries.
class DiamondIntegral {
 public:
  // `gray` is 8-bit, one channel (the caller converts).
  void Compute(const cv::Mat& gray);

  int width() const { return width_; }
  int height() const { return height_; }

  // Needs the diamond inside the image: m <= cx < width - m, m <= cy < height - m.
  std::uint32_t DiamondSum(int cx, int cy, int m) const {
    // Lower half and centre row: right ends on the anti-diagonal through
    // (cx + m + 1, cy), left ends on the diagonal through (cx - m, cy).
    // Upper half: right ends on the diagonal through (cx + m, cy - 1),
    // left ends on the anti-diagonal through (cx - m + 1, cy - 1).
    return Anti(cx + 1, cy + m) - Anti(cx + m + 2, cy - 1) - Diag(cx, cy + m) + Diag(cx - m - 1, cy - 1) +
           Diag(cx + m, cy - 1) - Diag(cx, cy - m - 1) - Anti(cx - m + 1, cy - 1) + Anti(cx + 1, cy - m - 1);
  }

  // Row pointers for loops over x: Anti(x, y) == AntiRow(y)[x].
  const std::uint32_t* AntiRow(int y) const { return anti_.data() + Offset(y); }
  const std::uint32_t* DiagRow(int y) const { return diag_.data() + Offset(y); }

 private:
  // Tables cover y = -1 .. height-1 and x = -1 .. width+1: the entries one
  // step outside the image that the segment differences reach.
  std::size_t Offset(int y) const { return static_cast<std::size_t>(y + 1) * stride_ + 1; }
  // Sum over j >= 0 of R(x + j, y - j), R(x, y) = sum of row y left of x.
  std::uint32_t Anti(int x, int y) const { return AntiRow(y)[x]; }
  // Sum over j >= 0 of R(x - j, y - j).
  std::uint32_t Diag(int x, int y) const { return DiagRow(y)[x]; }

  int width_ = 0;
  int height_ = 0;
  std::size_t stride_ = 0;
  // Sums wrap modulo 2^32 like IntegralImage's; a difference is exact
  // because every diamond sums to far less than 2^32.
  std::vector<std::uint32_t> anti_, diag_;
};

}  // namespace retrace

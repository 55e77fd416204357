#pragma once

// Internal: the Fast-Hessian inner loops, compiled for every SIMD target
// Highway knows (hessian_kernels.cc) and dispatched at run time.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace retrace::internal {

// One box of a box-filter pattern, relative to the filter's top-left corner
// in integral-image coordinates: pixels x in [x0, x1), y in [y0, y1).
struct WeightedBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int weight = 0;  // integer weight; the float normalisation is applied after summing
};

// The three second-derivative box filters of one SURF scale, scaled from the
// 9x9 pattern of Bay et al. (Fig. 1) exactly as OpenCV's SURF rounds them.
// Dxx and Dyy are written as "whole three-lobe box minus 3x the middle lobe",
// which equals the 1, -2, 1 lobes with half the memory reads.
struct HessianBoxes {
  int size = 0;
  WeightedBox dxx[2];
  WeightedBox dyy[2];
  WeightedBox dxy[4];
  float dxx_norm = 0;  // 1 / area of one Dxx lobe
  float dyy_norm = 0;
  float dxy_norm = 0;  // 1 / area of one Dxy quadrant
};

namespace detail {
// Bay et al.'s 9x9 lobes as OpenCV's SURF writes them: {x0, y0, x1, y1}.
inline constexpr int kDxxLobes[3][4] = {{0, 2, 3, 7}, {3, 2, 6, 7}, {6, 2, 9, 7}};
inline constexpr int kDxyQuadrants[4][4] = {{1, 1, 4, 4}, {5, 1, 8, 4}, {1, 5, 4, 8}, {5, 5, 8, 8}};
// round(v * size / 9) in integers. OpenCV rounds the float product; the two
// agree because v * size / 9 is never exactly a half (2 v size is even, 9
// times an odd number is not).
constexpr int ScaleCoordinate(int v, int size) { return (2 * v * size + 9) / 18; }
constexpr WeightedBox ScaledBox(const int (&box)[4], int size, int weight) {
  return {ScaleCoordinate(box[0], size), ScaleCoordinate(box[1], size), ScaleCoordinate(box[2], size),
          ScaleCoordinate(box[3], size), weight};
}
constexpr float InverseArea(const WeightedBox& b) { return 1.0f / static_cast<float>((b.x1 - b.x0) * (b.y1 - b.y0)); }
}  // namespace detail

constexpr HessianBoxes MakeHessianBoxes(int size) {
  HessianBoxes boxes;
  boxes.size = size;
  const WeightedBox left = detail::ScaledBox(detail::kDxxLobes[0], size, 1);
  const WeightedBox middle = detail::ScaledBox(detail::kDxxLobes[1], size, -3);
  const WeightedBox right = detail::ScaledBox(detail::kDxxLobes[2], size, 1);
  boxes.dxx[0] = {left.x0, left.y0, right.x1, right.y1, 1};
  boxes.dxx[1] = middle;
  boxes.dyy[0] = {left.y0, left.x0, right.y1, right.x1, 1};
  boxes.dyy[1] = {middle.y0, middle.x0, middle.y1, middle.x1, -3};
  boxes.dxx_norm = detail::InverseArea(middle);
  boxes.dyy_norm = boxes.dxx_norm;
  for (int k = 0; k < 4; ++k) {
    boxes.dxy[k] = detail::ScaledBox(detail::kDxyQuadrants[k], size, (k == 0 || k == 3) ? 1 : -1);
  }
  boxes.dxy_norm = detail::InverseArea(boxes.dxy[0]);
  return boxes;
}

// SURF's relative weight w = 0.9 between the box-filter Dxy and Dxx, Dyy
// (Bay et al., Eq. 4), squared in the determinant.
inline constexpr float kDxyWeightSquared = 0.81f;

// The integral image as seen by one octave with sampling step `step`:
// each row split into `step` column phases, so that the entries read for
// consecutive samples are consecutive in memory. Phase p of row y holds
// entries x = p, p + step, p + 2 step, ...; with step 1 it is the table itself.
struct PhasedIntegral {
  const std::int32_t* data = nullptr;
  std::size_t row_stride = 0;    // entries from one row to the next
  std::size_t phase_stride = 0;  // entries from one phase to the next
  int step = 1;
  const std::int32_t* at(int y, int x) const {
    return data + static_cast<std::size_t>(y) * row_stride + static_cast<std::size_t>(x % step) * phase_stride +
           x / step;
  }
};

// Rearranges an integral table (rows of `width` + 1 entries, `stride` apart,
// `height` + 1 rows) into step phases in *storage; returns the view. Any
// step; a plain gather.
PhasedIntegral MakePhasedIntegral(const std::int32_t* table, std::size_t stride, int width, int height, int step,
                                  std::vector<std::int32_t>* storage);

// The phases of step 2 t from those of step t (one SIMD even/odd split per
// phase), so each octave costs one pass over the table, not log2(step).
PhasedIntegral SplitPhases(const PhasedIntegral& coarse, int width, int height, std::vector<std::int32_t>* storage);

// det(H) at one filter origin (x0, y0) of the table, scalar: the reference
// the SIMD rows must reproduce bit for bit.
float HessianDeterminantAt(const std::int32_t* table, std::size_t stride, const HessianBoxes& boxes, int x0, int y0);
// Dxx + Dyy at one origin; its sign is the keypoint's Laplacian sign.
float HessianTraceAt(const std::int32_t* table, std::size_t stride, const HessianBoxes& boxes, int x0, int y0);

// The Dxy box filter is separable in the integral image: its four
// quadrants weigh 16 corners +-1 as (row weight) x (column weight), so
// Dxy = C(ya) - C(yb) - C(yc) + C(yd) with one row combination
// C(y)[j] = I(y, a + j) - I(y, b + j) - I(y, c + j) + I(y, d + j). Each C row
// serves the four det rows that read integral row y: 8 loads and a store
// per vector instead of 16 loads, where the filter is load-bound. Integer
// sums wrap exactly, so the regrouping is bit-identical. One cache per
// scale layer; Reset it before the layer's first row of a frame.
struct DxyRowCache {
  std::vector<std::int32_t> rows;  // slots x row_length
  std::vector<int> tags;           // the integral row each slot holds, -1 = none
  std::size_t row_length = 0;
  // Allocation-free once warm (same sizes every frame).
  void Reset(int slots, std::size_t length) {
    rows.resize(static_cast<std::size_t>(slots) * length);
    tags.assign(static_cast<std::size_t>(slots), -1);
    row_length = length;
  }
};

// det(H) for `count` filter origins (j * step, y0), j = 0 .. count - 1,
// into out[0 .. count). SIMD, dispatched to the best target of this CPU.
// With a cache (Reset to boxes.size + 1 slots of at least `count` entries),
// the scale layers with a specialised kernel reuse Dxy row combinations
// from earlier rows of the frame.
void HessianDeterminantRow(const PhasedIntegral& integral, const std::int32_t* table, std::size_t stride,
                           const HessianBoxes& boxes, int y0, int count, float* out, DxyRowCache* cache = nullptr);

// True when rows[1][1][j] exceeds `threshold` and all 26 neighbours of the
// 3x3x3 cell: rows[s][dy] is the det row dy - 1 around the candidate's in
// scale layer s - 1 around it. Strictly greater, as in OpenCV's SURF.
inline bool IsLocalMaximum(const float* const (&rows)[3][3], int j, float threshold) {
  const float v = rows[1][1][j];
  if (!(v > threshold)) return false;
  for (int s = 0; s < 3; ++s) {
    for (int dy = 0; dy < 3; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (s == 1 && dy == 1 && dx == 0) continue;
        if (!(v > rows[s][dy][j + dx])) return false;
      }
    }
  }
  return true;
}

// Writes the columns j in [begin, end) that are 3x3x3 local maxima above
// `threshold` (IsLocalMaximum) to `columns`, which must have room for
// end - begin, and returns how many. SIMD; rows must be readable at
// begin - 1 ... end.
int LocalMaximaColumns(const float* const (&rows)[3][3], int begin, int end, float threshold, int* columns);

// Name of the SIMD target the kernels dispatch to on this CPU ("AVX3_DL",
// "AVX2", "NEON", "EMU128", ...), for benchmark reports.
const char* SimdTargetName();

}  // namespace retrace::internal

// Fast-Hessian inner loops. Written with Highway so one source compiles for
// AVX-512, AVX2, SSE4, NEON/SVE and scalar, chosen at run time: OpenCV's own
// SURF (contrib, absent from Debian) is scalar here and ~8x slower.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "src/features/hessian_kernels.cc"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include <utility>

#include "src/features/hessian_kernels.h"

HWY_BEFORE_NAMESPACE();
namespace retrace::internal {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Pointers to the four corners of one box at filter origin j = 0; the SIMD
// loop reads them at +j.
struct BoxCorners {
  const std::int32_t* top_left;
  const std::int32_t* top_right;
  const std::int32_t* bottom_left;
  const std::int32_t* bottom_right;
};

inline BoxCorners CornersOf(const PhasedIntegral& integral, const WeightedBox& box, int y0) {
  return {integral.at(y0 + box.y0, box.x0), integral.at(y0 + box.y0, box.x1), integral.at(y0 + box.y1, box.x0),
          integral.at(y0 + box.y1, box.x1)};
}

template <class D>
HWY_INLINE hn::Vec<D> BoxSum(D d, const BoxCorners& c, std::size_t j) {
  // Integer lanes wrap, matching the modular scalar BoxSum.
  return hn::Add(hn::Sub(hn::LoadU(d, c.bottom_right + j), hn::LoadU(d, c.bottom_left + j)),
                 hn::Sub(hn::LoadU(d, c.top_left + j), hn::LoadU(d, c.top_right + j)));
}

// Calls body(j) for j = 0, lanes, 2 lanes, ... covering [0, n), n >= lanes.
// The ragged end is one more vector ending exactly at n: it recomputes a few
// samples (with identical results) instead of a slow scalar tail. One call
// site, so the body is inlined.
template <class Body>
HWY_INLINE void ForEachVector(std::size_t n, std::size_t lanes, const Body& body) {
  for (std::size_t j = 0;; j += lanes) {
    if (j + lanes > n) j = n - lanes;
    body(j);
    if (j + lanes == n) return;
  }
}

// One scale of one octave with its filter size and sampling step known at
// compile time. Every box corner then sits at a row pointer plus a column
// offset: a compile-time displacement in the first octave (step 1, ~80% of
// all samples) and, in the phased layout of a coarser octave, the corner's
// phase (p x phase_stride, at most step - 1 distinct values) plus a
// compile-time displacement. That is 10 row pointers and a few phase
// offsets where the generic loop below needs 32 corner pointers, more than
// x86 has registers: it spills, and ran the coarser octaves at half the
// first octave's speed per sample.
template <int kSize, int kStep>
void HessianRowPhased(const PhasedIntegral& integral, const std::int32_t* table, std::size_t stride, int y0, int count,
                      float* out, DxyRowCache* cache) {
  static constexpr HessianBoxes kBoxes = MakeHessianBoxes(kSize);
  const hn::ScalableTag<std::int32_t> di;
  const hn::ScalableTag<float> df;
  const std::size_t lanes = hn::Lanes(di);
  const auto n = static_cast<std::size_t>(count);
  if (n < lanes) {
    for (std::size_t j = 0; j < n; ++j) {
      out[j] = HessianDeterminantAt(table, stride, kBoxes, static_cast<int>(j) * kStep, y0);
    }
    return;
  }
  const std::size_t phase_stride = integral.phase_stride;
  // Entries from a row's start to pixel column x of sample 0.
  auto column = [phase_stride](int x) {
    return static_cast<std::size_t>(x % kStep) * phase_stride + static_cast<std::size_t>(x / kStep);
  };
  auto row = [&](int y) { return integral.data + static_cast<std::size_t>(y0 + y) * integral.row_stride; };
  const std::int32_t* xx_top = row(kBoxes.dxx[0].y0);
  const std::int32_t* xx_bottom = row(kBoxes.dxx[0].y1);
  const std::int32_t* yy_rows[4] = {row(kBoxes.dyy[0].y0), row(kBoxes.dyy[1].y0), row(kBoxes.dyy[1].y1),
                                    row(kBoxes.dyy[0].y1)};
  const std::int32_t* xy_rows[4] = {row(kBoxes.dxy[0].y0), row(kBoxes.dxy[0].y1), row(kBoxes.dxy[2].y0),
                                    row(kBoxes.dxy[2].y1)};
  const auto xx_norm = hn::Set(df, kBoxes.dxx_norm);
  const auto xy_norm = hn::Set(df, kBoxes.dxy_norm);
  const auto weight = hn::Set(df, kDxyWeightSquared);
  auto box = [&](const std::int32_t* top, const std::int32_t* bottom, int x0, int x1, std::size_t j) HWY_ATTR {
    const std::size_t c0 = column(x0) + j, c1 = column(x1) + j;
    return hn::Add(hn::Sub(hn::LoadU(di, bottom + c1), hn::LoadU(di, bottom + c0)),
                   hn::Sub(hn::LoadU(di, top + c0), hn::LoadU(di, top + c1)));
  };
  constexpr WeightedBox kQ0 = kBoxes.dxy[0], kQ1 = kBoxes.dxy[1];
  // Dxy through the cache: the combination rows C(ya), C(yb), C(yc), C(yd).
  const std::int32_t* dxy_rows[4] = {};
  if (cache != nullptr) {
    const int slots = kSize + 1;
    const int offsets[4] = {kBoxes.dxy[0].y0, kBoxes.dxy[0].y1, kBoxes.dxy[2].y0, kBoxes.dxy[2].y1};
    for (int k = 0; k < 4; ++k) {
      const int y = y0 + offsets[k];
      const auto slot = static_cast<std::size_t>(y % slots);
      std::int32_t* c = cache->rows.data() + slot * cache->row_length;
      if (cache->tags[slot] != y) {
        const std::int32_t* r = row(offsets[k]);
        ForEachVector(n, lanes, [&](std::size_t j) HWY_ATTR {
          const auto left = hn::Sub(hn::LoadU(di, r + column(kQ0.x0) + j), hn::LoadU(di, r + column(kQ0.x1) + j));
          const auto right = hn::Sub(hn::LoadU(di, r + column(kQ1.x1) + j), hn::LoadU(di, r + column(kQ1.x0) + j));
          hn::StoreU(hn::Add(left, right), di, c + j);
        });
        cache->tags[slot] = y;
      }
      dxy_rows[k] = c;
    }
  }
  auto compute = [&](std::size_t j) HWY_ATTR {
    constexpr WeightedBox kXx = kBoxes.dxx[0], kXm = kBoxes.dxx[1];
    constexpr WeightedBox kYy = kBoxes.dyy[0];
    const auto middle_x = box(xx_top, xx_bottom, kXm.x0, kXm.x1, j);
    const auto ixx = hn::Sub(box(xx_top, xx_bottom, kXx.x0, kXx.x1, j), hn::Add(middle_x, hn::Add(middle_x, middle_x)));
    const auto middle_y = box(yy_rows[1], yy_rows[2], kYy.x0, kYy.x1, j);
    const auto iyy =
        hn::Sub(box(yy_rows[0], yy_rows[3], kYy.x0, kYy.x1, j), hn::Add(middle_y, hn::Add(middle_y, middle_y)));
    const auto ixy = cache != nullptr ? hn::Add(hn::Sub(hn::LoadU(di, dxy_rows[0] + j), hn::LoadU(di, dxy_rows[1] + j)),
                                                hn::Sub(hn::LoadU(di, dxy_rows[3] + j), hn::LoadU(di, dxy_rows[2] + j)))
                                      : hn::Add(hn::Sub(box(xy_rows[0], xy_rows[1], kQ0.x0, kQ0.x1, j),
                                                        box(xy_rows[0], xy_rows[1], kQ1.x0, kQ1.x1, j)),
                                                hn::Sub(box(xy_rows[2], xy_rows[3], kQ1.x0, kQ1.x1, j),
                                                        box(xy_rows[2], xy_rows[3], kQ0.x0, kQ0.x1, j)));
    const auto dxx = hn::Mul(hn::ConvertTo(df, ixx), xx_norm);
    const auto dyy = hn::Mul(hn::ConvertTo(df, iyy), xx_norm);
    const auto dxy = hn::Mul(hn::ConvertTo(df, ixy), xy_norm);
    hn::StoreU(hn::Sub(hn::Mul(dxx, dyy), hn::Mul(weight, hn::Mul(dxy, dxy))), df, out + j);
  };
  ForEachVector(n, lanes, compute);
}

// Runs the specialised kernel when (size, step) is one it was instantiated
// for: the first octave up to 8 layers per octave (9 + 6 l, l = 0 .. 9),
// octaves 2-4 of the default scale space (up to 3 layers, l = 0 .. 4).
template <int kStep, int... kLayers>
bool HessianRowPhasedBySize(std::integer_sequence<int, kLayers...>, int size, const PhasedIntegral& integral,
                            const std::int32_t* table, std::size_t stride, int y0, int count, float* out,
                            DxyRowCache* cache) {
  return (
      (size == (9 + 6 * kLayers) * kStep
           ? (HessianRowPhased<(9 + 6 * kLayers) * kStep, kStep>(integral, table, stride, y0, count, out, cache), true)
           : false) ||
      ...);
}

bool HessianRowSpecialised(const PhasedIntegral& integral, const std::int32_t* table, std::size_t stride, int size,
                           int y0, int count, float* out, DxyRowCache* cache) {
  auto run = [&](auto step, auto layers) {
    return HessianRowPhasedBySize<decltype(step)::value>(layers, size, integral, table, stride, y0, count, out, cache);
  };
  switch (integral.step) {
    case 1: return run(std::integral_constant<int, 1>(), std::make_integer_sequence<int, 10>());
    case 2: return run(std::integral_constant<int, 2>(), std::make_integer_sequence<int, 5>());
    case 4: return run(std::integral_constant<int, 4>(), std::make_integer_sequence<int, 5>());
    case 8: return run(std::integral_constant<int, 8>(), std::make_integer_sequence<int, 5>());
    default: return false;
  }
}

void HessianDeterminantRowImpl(const PhasedIntegral& integral, const std::int32_t* table, std::size_t stride,
                               const HessianBoxes& boxes, int y0, int count, float* out, DxyRowCache* cache) {
  if (HessianRowSpecialised(integral, table, stride, boxes.size, y0, count, out, cache)) return;
  const hn::ScalableTag<std::int32_t> di;
  const hn::ScalableTag<float> df;
  const std::size_t lanes = hn::Lanes(di);

  BoxCorners xx[2], yy[2], xy[4];
  for (int k = 0; k < 2; ++k) xx[k] = CornersOf(integral, boxes.dxx[k], y0);
  for (int k = 0; k < 2; ++k) yy[k] = CornersOf(integral, boxes.dyy[k], y0);
  for (int k = 0; k < 4; ++k) xy[k] = CornersOf(integral, boxes.dxy[k], y0);

  const auto xx_norm = hn::Set(df, boxes.dxx_norm);
  const auto yy_norm = hn::Set(df, boxes.dyy_norm);
  const auto xy_norm = hn::Set(df, boxes.dxy_norm);
  const auto weight = hn::Set(df, kDxyWeightSquared);

  const auto n = static_cast<std::size_t>(count);
  auto compute = [&](std::size_t j) HWY_ATTR {
    const auto whole_x = BoxSum(di, xx[0], j);
    const auto middle_x = BoxSum(di, xx[1], j);
    const auto ixx = hn::Sub(whole_x, hn::Add(middle_x, hn::Add(middle_x, middle_x)));
    const auto whole_y = BoxSum(di, yy[0], j);
    const auto middle_y = BoxSum(di, yy[1], j);
    const auto iyy = hn::Sub(whole_y, hn::Add(middle_y, hn::Add(middle_y, middle_y)));
    const auto ixy = hn::Add(hn::Sub(BoxSum(di, xy[0], j), BoxSum(di, xy[1], j)),
                             hn::Sub(BoxSum(di, xy[3], j), BoxSum(di, xy[2], j)));
    const auto dxx = hn::Mul(hn::ConvertTo(df, ixx), xx_norm);
    const auto dyy = hn::Mul(hn::ConvertTo(df, iyy), yy_norm);
    const auto dxy = hn::Mul(hn::ConvertTo(df, ixy), xy_norm);
    const auto det = hn::Sub(hn::Mul(dxx, dyy), hn::Mul(weight, hn::Mul(dxy, dxy)));
    hn::StoreU(det, df, out + j);
  };
  if (n < lanes) {
    for (std::size_t j = 0; j < n; ++j) {
      out[j] = HessianDeterminantAt(table, stride, boxes, static_cast<int>(j) * integral.step, y0);
    }
    return;
  }
  ForEachVector(n, lanes, compute);
}

int LocalMaximaColumnsImpl(const float* const (&rows)[3][3], int begin, int end, float threshold, int* columns) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const int lanes = static_cast<int>(hn::Lanes(df));
  const auto limit = hn::Set(df, threshold);
  // The largest of a row's three samples around j, and of three rows.
  // "Greater than every neighbour" is tested as "greater than their
  // maximum": a tree of maxima instead of a serial chain of mask ANDs (det
  // values are finite, so the two agree).
  auto max3 = [&](const float* row) HWY_ATTR {
    return hn::Max(hn::Max(hn::LoadU(df, row - 1), hn::LoadU(df, row)), hn::LoadU(df, row + 1));
  };
  auto max9 = [&](const float* const(&layer)[3], int at)
                  HWY_ATTR { return hn::Max(hn::Max(max3(layer[0] + at), max3(layer[1] + at)), max3(layer[2] + at)); };
  auto above_own_layer = [&](int at) HWY_ATTR {
    const float* centre_row = rows[1][1] + at;
    const auto centre = hn::LoadU(df, centre_row);
    const auto sides = hn::Max(hn::LoadU(df, centre_row - 1), hn::LoadU(df, centre_row + 1));
    const auto own = hn::Max(hn::Max(max3(rows[1][0] + at), max3(rows[1][2] + at)), sides);
    return hn::And(hn::Gt(centre, limit), hn::Gt(centre, own));
  };
  // Two passes per chunk of vectors, neither with a data-dependent branch:
  // about half the vectors hold a sample above a threshold of 200 and a
  // third a maximum of their own layer, so any branch on them mispredicts
  // (it cost a fifth of detection). Pass 1 lists the vectors with an own-
  // layer maximum; pass 2 tests those against the neighbouring scales and
  // compresses the surviving columns into `columns`.
  constexpr int kChunk = 64;
  int listed[kChunk];
  int found = 0;
  int j = begin;
  while (j + lanes <= end) {
    int count = 0;
    for (; count < kChunk && j + lanes <= end; j += lanes) {
      listed[count] = j;
      count += hn::AllFalse(df, above_own_layer(j)) ? 0 : 1;
    }
    for (int i = 0; i < count; ++i) {
      const int at = listed[i];
      const auto centre = hn::LoadU(df, rows[1][1] + at);
      const auto is_max = hn::And(above_own_layer(at), hn::Gt(centre, hn::Max(max9(rows[0], at), max9(rows[2], at))));
      // A full vector store: `columns` has room for end - begin entries and
      // found + lanes <= at + lanes - begin <= end - begin.
      // Compressed in a register: a compressing store to memory is
      // microcoded on AMD Zen 4.
      const auto keep = hn::RebindMask(di, is_max);
      hn::StoreU(hn::Compress(hn::Iota(di, at), keep), di, columns + found);
      found += static_cast<int>(hn::CountTrue(di, keep));
    }
  }
  for (; j < end; ++j) {
    if (IsLocalMaximum(rows, j, threshold)) columns[found++] = j;
  }
  return found;
}

// even[k] = src[2k], odd[k] = src[2k + 1] for 2k (+1) < n.
void DeinterleaveImpl(const std::int32_t* src, std::size_t n, std::int32_t* even, std::int32_t* odd) {
  const hn::ScalableTag<std::int32_t> d;
  const std::size_t lanes = hn::Lanes(d);
  std::size_t k = 0;
#if HWY_TARGET != HWY_SCALAR  // one-lane vectors have nothing to concatenate
  for (; 2 * k + 2 * lanes <= n; k += lanes) {
    const auto lo = hn::LoadU(d, src + 2 * k);
    const auto hi = hn::LoadU(d, src + 2 * k + lanes);
    hn::StoreU(hn::ConcatEven(d, hi, lo), d, even + k);
    hn::StoreU(hn::ConcatOdd(d, hi, lo), d, odd + k);
  }
#else
  (void)lanes;
#endif
  for (; 2 * k < n; ++k) {
    even[k] = src[2 * k];
    if (2 * k + 1 < n) odd[k] = src[2 * k + 1];
  }
}

std::int64_t HessianTargetImpl() { return HWY_TARGET; }

}  // namespace HWY_NAMESPACE
}  // namespace retrace::internal
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <cmath>

namespace retrace::internal {

HWY_EXPORT(HessianDeterminantRowImpl);
HWY_EXPORT(LocalMaximaColumnsImpl);
HWY_EXPORT(HessianTargetImpl);
HWY_EXPORT(DeinterleaveImpl);

const char* SimdTargetName() { return hwy::TargetName(HWY_DYNAMIC_DISPATCH(HessianTargetImpl)()); }

namespace {

std::uint32_t ModularBoxSum(const std::int32_t* table, std::size_t stride, const WeightedBox& b, int x0, int y0) {
  auto at = [&](int y, int x) {
    return static_cast<std::uint32_t>(table[static_cast<std::size_t>(y0 + y) * stride + x0 + x]);
  };
  return at(b.y1, b.x1) - at(b.y1, b.x0) + (at(b.y0, b.x0) - at(b.y0, b.x1));
}

struct Derivatives {
  float dxx, dyy, dxy;
};

Derivatives DerivativesAt(const std::int32_t* table, std::size_t stride, const HessianBoxes& b, int x0, int y0) {
  auto sum = [&](const WeightedBox& box) { return ModularBoxSum(table, stride, box, x0, y0); };
  // Same integer expression, in the same order, as the SIMD lanes.
  const std::uint32_t mx = sum(b.dxx[1]);
  const std::uint32_t my = sum(b.dyy[1]);
  const auto ixx = static_cast<std::int32_t>(sum(b.dxx[0]) - (mx + (mx + mx)));
  const auto iyy = static_cast<std::int32_t>(sum(b.dyy[0]) - (my + (my + my)));
  const auto ixy = static_cast<std::int32_t>((sum(b.dxy[0]) - sum(b.dxy[1])) + (sum(b.dxy[3]) - sum(b.dxy[2])));
  return {static_cast<float>(ixx) * b.dxx_norm, static_cast<float>(iyy) * b.dyy_norm,
          static_cast<float>(ixy) * b.dxy_norm};
}

}  // namespace

namespace {
std::size_t PaddedPhaseLength(std::size_t entries, int step) {
  return ((entries + static_cast<std::size_t>(step) - 1) / step + 15) & ~std::size_t{15};
}
}  // namespace

PhasedIntegral MakePhasedIntegral(const std::int32_t* table, std::size_t stride, int width, int height, int step,
                                  std::vector<std::int32_t>* storage) {
  if (step == 1) return {table, stride, 0, 1};
  const auto entries = static_cast<std::size_t>(width) + 1;
  const std::size_t phase_stride = PaddedPhaseLength(entries, step);
  const std::size_t row_stride = phase_stride * static_cast<std::size_t>(step);
  storage->resize(row_stride * (static_cast<std::size_t>(height) + 1));
  for (int y = 0; y <= height; ++y) {
    const std::int32_t* src = table + static_cast<std::size_t>(y) * stride;
    std::int32_t* dst = storage->data() + static_cast<std::size_t>(y) * row_stride;
    for (int p = 0; p < step; ++p) {
      std::int32_t* phase = dst + static_cast<std::size_t>(p) * phase_stride;
      std::size_t k = 0;
      for (std::size_t x = static_cast<std::size_t>(p); x < entries; x += step) phase[k++] = src[x];
    }
  }
  return {storage->data(), row_stride, phase_stride, step};
}

PhasedIntegral SplitPhases(const PhasedIntegral& coarse, int width, int height, std::vector<std::int32_t>* storage) {
  const auto entries = static_cast<std::size_t>(width) + 1;
  const int t = coarse.step;
  const int step = 2 * t;
  const std::size_t phase_stride = PaddedPhaseLength(entries, step);
  const std::size_t row_stride = phase_stride * static_cast<std::size_t>(step);
  storage->resize(row_stride * (static_cast<std::size_t>(height) + 1));
  const PhasedIntegral fine{storage->data(), row_stride, phase_stride, step};
  for (int y = 0; y <= height; ++y) {
    for (int p = 0; p < t; ++p) {
      // Phase p of step t holds x = p, p + t, p + 2t, ...: its even entries
      // are phase p of step 2t, its odd ones phase p + t.
      const std::size_t len = (entries - static_cast<std::size_t>(p) + t - 1) / t;
      HWY_DYNAMIC_DISPATCH(DeinterleaveImpl)
      (coarse.at(y, p), len, const_cast<std::int32_t*>(fine.at(y, p)), const_cast<std::int32_t*>(fine.at(y, p + t)));
    }
  }
  return fine;
}

float HessianDeterminantAt(const std::int32_t* table, std::size_t stride, const HessianBoxes& boxes, int x0, int y0) {
  const Derivatives d = DerivativesAt(table, stride, boxes, x0, y0);
  return d.dxx * d.dyy - kDxyWeightSquared * (d.dxy * d.dxy);
}

float HessianTraceAt(const std::int32_t* table, std::size_t stride, const HessianBoxes& boxes, int x0, int y0) {
  const Derivatives d = DerivativesAt(table, stride, boxes, x0, y0);
  return d.dxx + d.dyy;
}

void HessianDeterminantRow(const PhasedIntegral& integral, const std::int32_t* table, std::size_t stride,
                           const HessianBoxes& boxes, int y0, int count, float* out, DxyRowCache* cache) {
  HWY_DYNAMIC_DISPATCH(HessianDeterminantRowImpl)(integral, table, stride, boxes, y0, count, out, cache);
}

int LocalMaximaColumns(const float* const (&rows)[3][3], int begin, int end, float threshold, int* columns) {
  return HWY_DYNAMIC_DISPATCH(LocalMaximaColumnsImpl)(rows, begin, end, threshold, columns);
}

}  // namespace retrace::internal
#endif  // HWY_ONCE

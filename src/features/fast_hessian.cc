#include "retrace/features/fast_hessian.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>

#include <opencv2/core.hpp>  // Matx::solve is defined in operations.hpp

#include "retrace/features/integral_image.h"
#include "src/features/hessian_kernels.h"
#include "src/features/surf_orientation.h"

namespace retrace {

using internal::HessianBoxes;

Status FastHessianOptions::Check() const {
  auto invalid = [](const std::string& what) { return Status::InvalidArgument("FastHessianOptions: " + what); };
  if (!std::isfinite(hessian_threshold) || hessian_threshold < 0) {
    return invalid("hessian_threshold must be a finite value >= 0, got " + std::to_string(hessian_threshold));
  }
  if (octaves < 1 || octaves > 8) {
    return invalid("octaves must be in [1, 8], got " + std::to_string(octaves));
  }
  if (layers_per_octave < 1 || layers_per_octave > 8) {
    return invalid("layers_per_octave must be in [1, 8], got " + std::to_string(layers_per_octave));
  }
  if (initial_sampling_step < 1 || initial_sampling_step > 8) {
    return invalid("initial_sampling_step must be in [1, 8], got " + std::to_string(initial_sampling_step));
  }
  if (max_keypoints < 0) {
    return invalid("max_keypoints must be >= 0 (0 keeps all), got " + std::to_string(max_keypoints));
  }
  if (!mask.empty() && mask.type() != CV_8UC1) {
    return invalid("mask must be CV_8UC1 (non-zero = keep), got type " + std::to_string(mask.type()));
  }
  return Status::Ok();
}

namespace {

// One filter of the scale space as laid out for an octave.
struct ScaleLayer {
  HessianBoxes boxes;
  int margin = 0;     // det row/column of filter origin 0: (size / 2) / step
  int samples_y = 0;  // filter origins that fit vertically
  int samples_x = 0;
  int row_count = 0;  // det columns computed per row: samples_x, clipped to the octave's columns
};

// Solves the 3x3 system of the quadratic fit around a 3x3x3 maximum
// (Brown and Lowe 2002, as SURF uses it); false when the offset leaves the
// cell, which marks an unstable extremum.
bool InterpolateMaximum(const float (&n)[3][9], int step, int scale_step, Keypoint* kp) {
  const cv::Vec3f b(-(n[1][5] - n[1][3]) / 2, -(n[1][7] - n[1][1]) / 2, -(n[2][4] - n[0][4]) / 2);
  const float dxy = (n[1][8] - n[1][6] - n[1][2] + n[1][0]) / 4;
  const float dxs = (n[2][5] - n[2][3] - n[0][5] + n[0][3]) / 4;
  const float dys = (n[2][7] - n[2][1] - n[0][7] + n[0][1]) / 4;
  const cv::Matx33f a(n[1][3] - 2 * n[1][4] + n[1][5], dxy, dxs,  //
                      dxy, n[1][1] - 2 * n[1][4] + n[1][7], dys,  //
                      dxs, dys, n[0][4] - 2 * n[1][4] + n[2][4]);
  const cv::Vec3f x = a.solve(b, cv::DECOMP_LU);
  const bool ok =
      (x[0] != 0 || x[1] != 0 || x[2] != 0) && std::abs(x[0]) <= 1 && std::abs(x[1]) <= 1 && std::abs(x[2]) <= 1;
  if (!ok) return false;
  kp->x += x[0] * static_cast<float>(step);
  kp->y += x[1] * static_cast<float>(step);
  kp->size = std::round(kp->size + x[2] * static_cast<float>(scale_step));
  return true;
}

bool StrongerFirst(const Keypoint& a, const Keypoint& b) {
  if (a.response != b.response) return a.response > b.response;
  if (a.y != b.y) return a.y < b.y;
  if (a.x != b.x) return a.x < b.x;
  return a.size < b.size;
}

}  // namespace

struct FastHessianDetector::Impl {
  FastHessianOptions options;
  Status options_status;
  IntegralImage integral;  // for Detect(image)
  // One workspace per octave: buffers keep their octave's size from frame
  // to frame, so a warm detector neither allocates nor clears memory.
  struct OctaveWorkspace {
    std::vector<std::int32_t> phases;        // the octave's phased copy of the table
    std::vector<ScaleLayer> layers;          // layers_per_octave + 2
    std::vector<float> ring;                 // 3 det rows per layer
    std::vector<internal::DxyRowCache> dxy;  // per layer (hessian_kernels.h)
    std::vector<int> candidates;
    internal::PhasedIntegral phased;  // view of `phases` (or of the table)
    int ring_cols = 0;

    float* RingRow(int layer, int row) {
      return ring.data() + (static_cast<std::size_t>(layer) * 3 + static_cast<std::size_t>(row % 3)) *
                               static_cast<std::size_t>(ring_cols);
    }
  };
  std::vector<OctaveWorkspace> workspaces;
  std::vector<std::pair<float, std::uint32_t>> order;  // SortStrongestFirst's keys
  std::vector<Keypoint> sorted;

  // Sorts on (response, index) keys, then one gather: it moves 8 bytes per
  // swap instead of a 28-byte keypoint and compares floats, not four fields
  // (sorting took 3 % of detection). Equal responses fall back to
  // StrongerFirst, so the order is the same total order as before. Keeps
  // the first `keep` (0 = all): with a cap, nth_element picks them and only
  // they are sorted and gathered.
  void SortStrongestFirst(std::vector<Keypoint>* keypoints, std::size_t keep) {
    order.resize(keypoints->size());
    for (std::size_t i = 0; i < keypoints->size(); ++i) {
      order[i] = {(*keypoints)[i].response, static_cast<std::uint32_t>(i)};
    }
    auto stronger = [keypoints](const auto& a, const auto& b) {
      if (a.first != b.first) return a.first > b.first;
      return StrongerFirst((*keypoints)[a.second], (*keypoints)[b.second]);
    };
    if (keep == 0 || keep > order.size()) keep = order.size();
    const auto kept_end = order.begin() + static_cast<std::ptrdiff_t>(keep);
    if (kept_end != order.end()) std::nth_element(order.begin(), kept_end, order.end(), stronger);
    std::sort(order.begin(), kept_end, stronger);
    sorted.resize(keep);
    for (std::size_t i = 0; i < keep; ++i) sorted[i] = (*keypoints)[order[i].second];
    keypoints->resize(keep);
    std::copy(sorted.begin(), sorted.end(), keypoints->begin());  // the caller keeps its buffer
  }

  void DetectOctave(const IntegralImage& table, int octave, std::vector<Keypoint>* out, DetectionStats* stats);
};

void FastHessianDetector::Impl::DetectOctave(const IntegralImage& table, int octave, std::vector<Keypoint>* out,
                                             DetectionStats* stats) {
  const int step = options.initial_sampling_step << octave;
  const int width = table.width();
  const int height = table.height();
  const int rows = height / step;
  const int cols = width / step;
  const int layer_count = options.layers_per_octave + 2;
  const auto threshold = static_cast<float>(options.hessian_threshold);
  if (workspaces.size() <= static_cast<std::size_t>(octave)) {
    workspaces.resize(static_cast<std::size_t>(octave) + 1);
  }
  OctaveWorkspace& ws = workspaces[static_cast<std::size_t>(octave)];
  std::vector<ScaleLayer>& layers = ws.layers;
  std::vector<int>& candidates = ws.candidates;
  auto RingRow = [&ws](int layer, int row) { return ws.RingRow(layer, row); };

  layers.resize(static_cast<std::size_t>(layer_count));
  for (int l = 0; l < layer_count; ++l) {
    ScaleLayer& layer = layers[static_cast<std::size_t>(l)];
    const int size = FastHessianOptions::FilterSize(octave, l);
    layer.boxes = internal::MakeHessianBoxes(size);
    layer.margin = (size / 2) / step;
    layer.samples_y = 1 + (height - size) / step;
    layer.samples_x = 1 + (width - size) / step;
    layer.row_count = std::max(0, std::min(layer.samples_x, cols - layer.margin));
  }
  // Octave 0 reads the table (or a gather of it for a sampling step > 1);
  // every later octave halves the previous octave's phases.
  const internal::PhasedIntegral phased =
      octave == 0
          ? internal::MakePhasedIntegral(table.data(), table.stride(), width, height, step, &ws.phases)
          : internal::SplitPhases(workspaces[static_cast<std::size_t>(octave) - 1].phased, width, height, &ws.phases);
  ws.phased = phased;

  ws.ring_cols = cols;
  ws.ring.resize(static_cast<std::size_t>(layer_count) * 3 * static_cast<std::size_t>(cols));
  candidates.resize(static_cast<std::size_t>(cols));
  ws.dxy.resize(static_cast<std::size_t>(layer_count));
  for (int l = 0; l < layer_count; ++l) {
    const ScaleLayer& layer = layers[static_cast<std::size_t>(l)];
    ws.dxy[static_cast<std::size_t>(l)].Reset(layer.boxes.size + 1, static_cast<std::size_t>(layer.row_count));
  }

  // A middle layer's maxima need a full 3x3x3 neighbourhood in the layer
  // above, the largest filter (OpenCV's margin, so the same points qualify).
  auto nms_margin = [&](int l) { return layers[static_cast<std::size_t>(l + 1)].margin + 1; };
  const int first_row = nms_margin(1) - 1;
  const int last_row = rows - nms_margin(1);  // inclusive: last row any layer needs

  auto compute_row = [&](int r) {
    for (int l = 0; l < layer_count; ++l) {
      const ScaleLayer& layer = layers[static_cast<std::size_t>(l)];
      float* dst = RingRow(l, r);
      const int origin = r - layer.margin;
      if (origin < 0 || origin >= layer.samples_y) {
        std::fill(dst, dst + cols, 0.0f);
        continue;
      }
      const int count = layer.row_count;
      std::fill(dst, dst + layer.margin, 0.0f);
      internal::HessianDeterminantRow(phased, table.data(), table.stride(), layer.boxes, origin * step, count,
                                      dst + layer.margin, &ws.dxy[static_cast<std::size_t>(l)]);
      std::fill(dst + layer.margin + count, dst + cols, 0.0f);
    }
  };

  auto suppress_row = [&](int r) {
    for (int l = 1; l <= options.layers_per_octave; ++l) {
      const int margin = nms_margin(l);
      if (r < margin || r >= rows - margin || cols - margin <= margin) continue;
      const float* const rows3[3][3] = {{RingRow(l - 1, r - 1), RingRow(l - 1, r), RingRow(l - 1, r + 1)},
                                        {RingRow(l, r - 1), RingRow(l, r), RingRow(l, r + 1)},
                                        {RingRow(l + 1, r - 1), RingRow(l + 1, r), RingRow(l + 1, r + 1)}};
      const int found = internal::LocalMaximaColumns(rows3, margin, cols - margin, threshold, candidates.data());
      for (int k = 0; k < found; ++k) {
        const int c = candidates[static_cast<std::size_t>(k)];
        const float value = rows3[1][1][c];
        float n[3][9];
        for (int s = 0; s < 3; ++s) {
          for (int dy = 0; dy < 3; ++dy) {
            for (int dx = 0; dx < 3; ++dx) n[s][dy * 3 + dx] = rows3[s][dy][c + dx - 1];
          }
        }
        ++stats->local_maxima;
        const ScaleLayer& layer = layers[static_cast<std::size_t>(l)];
        const int size = layer.boxes.size;
        const int origin_y = step * (r - layer.margin);
        const int origin_x = step * (c - layer.margin);
        Keypoint kp;
        kp.x = static_cast<float>(origin_x) + static_cast<float>(size - 1) * 0.5f;
        kp.y = static_cast<float>(origin_y) + static_cast<float>(size - 1) * 0.5f;
        kp.size = static_cast<float>(size);
        kp.response = value;
        kp.octave = octave;
        const int scale_step = size - layers[static_cast<std::size_t>(l - 1)].boxes.size;
        if (!InterpolateMaximum(n, step, scale_step, &kp)) {
          ++stats->rejected_interpolation;
          continue;
        }
        if (!options.mask.empty()) {
          const int mx = std::clamp(static_cast<int>(std::lround(kp.x)), 0, width - 1);
          const int my = std::clamp(static_cast<int>(std::lround(kp.y)), 0, height - 1);
          if (options.mask.at<std::uint8_t>(my, mx) == 0) {
            ++stats->rejected_mask;
            continue;
          }
        }
        // Only for the points kept: the trace reads 32 scattered corners.
        const float trace = internal::HessianTraceAt(table.data(), table.stride(), layer.boxes, origin_x, origin_y);
        kp.laplacian = (trace > 0) - (trace < 0);
        out->push_back(kp);
      }
    }
  };

  for (int r = first_row; r <= last_row; ++r) {
    compute_row(r);
    if (r >= first_row + 2) suppress_row(r - 1);
  }
}

FastHessianDetector::FastHessianDetector(FastHessianOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->options_status = impl_->options.Check();
}
FastHessianDetector::~FastHessianDetector() = default;
FastHessianDetector::FastHessianDetector(FastHessianDetector&&) noexcept = default;
FastHessianDetector& FastHessianDetector::operator=(FastHessianDetector&&) noexcept = default;

const FastHessianOptions& FastHessianDetector::options() const { return impl_->options; }

DetectionStats FastHessianDetector::Detect(const cv::Mat& image, std::vector<Keypoint>* keypoints) {
  keypoints->clear();
  DetectionStats stats;
  if (Status status = impl_->integral.Compute(image); !status.ok()) {
    stats.status = status.WithContext("Fast-Hessian");
    return stats;
  }
  return Detect(impl_->integral, keypoints);
}

DetectionStats FastHessianDetector::Detect(const IntegralImage& integral, std::vector<Keypoint>* keypoints) {
  const auto start = std::chrono::steady_clock::now();
  keypoints->clear();
  DetectionStats stats;
  const FastHessianOptions& options = impl_->options;
  if (!impl_->options_status.ok()) {
    stats.status = impl_->options_status;
    return stats;
  }
  if (integral.empty()) {
    stats.status = Status::InvalidArgument("Fast-Hessian: the integral image is empty");
    return stats;
  }
  const int min_side = options.MinImageSide();
  if (integral.width() < min_side || integral.height() < min_side) {
    stats.status = Status::InvalidArgument(
        "Fast-Hessian: image is " + std::to_string(integral.width()) + "x" + std::to_string(integral.height()) +
        " pixels; the smallest scale space (filters up to " +
        std::to_string(FastHessianOptions::FilterSize(0, options.layers_per_octave + 1)) + " px) needs at least " +
        std::to_string(min_side) + "x" + std::to_string(min_side));
    return stats;
  }
  if (!options.mask.empty() && (options.mask.cols != integral.width() || options.mask.rows != integral.height())) {
    stats.status = Status::InvalidArgument("Fast-Hessian: mask is " + std::to_string(options.mask.cols) + "x" +
                                           std::to_string(options.mask.rows) + " but the image is " +
                                           std::to_string(integral.width()) + "x" + std::to_string(integral.height()));
    return stats;
  }

  for (int octave = 0; octave < options.octaves; ++octave) {
    const int step = options.initial_sampling_step << octave;
    const int top = FastHessianOptions::FilterSize(octave, options.layers_per_octave + 1);
    // An octave whose largest filter, with its 3x3 neighbourhood, does not
    // fit has no valid maxima; the coarser ones fit even less.
    if (top + 2 * step > integral.width() || top + 2 * step > integral.height()) break;
    impl_->DetectOctave(integral, octave, keypoints, &stats);
    ++stats.octaves_run;
  }

  if (options.max_keypoints > 0 && keypoints->size() > static_cast<std::size_t>(options.max_keypoints)) {
    stats.dropped_by_cap = static_cast<int>(keypoints->size()) - options.max_keypoints;
  }
  impl_->SortStrongestFirst(keypoints, static_cast<std::size_t>(options.max_keypoints));
  // Orientation does not change the response, so only the kept points pay.
  if (!options.upright) internal::AssignSurfOrientations(integral, keypoints);
  stats.keypoints = static_cast<int>(keypoints->size());
  stats.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

}  // namespace retrace

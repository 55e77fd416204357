#pragma once

#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/features/keypoint.h"

namespace retrace {

class IntegralImage;

// Options of the Fast-Hessian detector (SURF detection, Bay et al., CVIU
// 2008, Section 3). Defaults are the seed paper's experiment (Table 2:
// threshold 200) and the SURF paper's scale space (4 octaves x 3 layers).
struct FastHessianOptions {
  // Minimum determinant of the area-normalised box-filter Hessian for a
  // point to count. The seed paper uses 200; raise it (400-800) for fewer,
  // stronger points, lower it in low-texture scenes.
  double hessian_threshold = 200.0;
  // Number of octaves; filter sizes double each octave. 4 reaches a 210 px
  // filter (scale ~ 28 px), enough for 640x480; fewer is faster.
  int octaves = 4;
  // Layers in which maxima are searched per octave (SURF: 3). Each octave
  // evaluates layers_per_octave + 2 filters (one above, one below) so the
  // 3x3x3 non-maximum suppression has neighbours in scale.
  int layers_per_octave = 3;
  // Sampling step of the first octave in pixels (SURF: 1); doubled each
  // octave. 2 is ~4x faster and loses the finest points.
  int initial_sampling_step = 1;
  // Skip orientation assignment: keypoints get angle = -1. The seed paper's
  // camera stays level, and upright points are faster and match better then.
  bool upright = true;
  // Keep at most this many keypoints, the strongest by response; 0 = all.
  int max_keypoints = 0;
  // Optional region mask (CV_8UC1, same size as the image): a keypoint is
  // kept only where the mask is non-zero at its (rounded) position. Use it to
  // hide the vehicle's own body or an on-screen overlay. Empty = everywhere.
  cv::Mat mask;

  // OK, or InvalidArgument naming the field that is out of range and why.
  Status Check() const;

  // The filter side of `layer` (0 .. layers_per_octave + 1) in `octave`:
  // (9 + 6 * layer) << octave, the SURF paper's scale space.
  static int FilterSize(int octave, int layer) { return (9 + 6 * layer) << octave; }
  // Smallest image side on which at least the first octave can run.
  int MinImageSide() const { return FilterSize(0, layers_per_octave + 1) + 2 * initial_sampling_step; }
};

// What one Detect call did.
struct DetectionStats {
  Status status;
  int keypoints = 0;               // returned
  int local_maxima = 0;            // 3x3x3 maxima above the threshold
  int rejected_interpolation = 0;  // maxima whose sub-pixel fit left the 3x3x3 cell
  int rejected_mask = 0;           // maxima outside the region mask
  int dropped_by_cap = 0;          // removed by max_keypoints
  int octaves_run = 0;             // octaves that fit into the image
  double milliseconds = 0;         // wall time of the call
};

// Fast-Hessian detector with a reusable workspace: after the first frame of a
// given size, Detect allocates nothing (the keypoint vector keeps its
// capacity too). Not thread-safe; use one detector per thread.
class FastHessianDetector {
 public:
  explicit FastHessianDetector(FastHessianOptions options = {});
  ~FastHessianDetector();
  FastHessianDetector(FastHessianDetector&&) noexcept;
  FastHessianDetector& operator=(FastHessianDetector&&) noexcept;

  const FastHessianOptions& options() const;

  // Detects keypoints in an 8-bit grey, BGR or BGRA image. Keypoints come
  // back sorted by descending response (ties by y, then x), so the order is
  // reproducible. On error *keypoints is empty and stats.status says why.
  DetectionStats Detect(const cv::Mat& image, std::vector<Keypoint>* keypoints);

  // Detects on an integral image the caller already has (the feature
  // extractor shares one with BRIEF).
  DetectionStats Detect(const IntegralImage& integral, std::vector<Keypoint>* keypoints);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

#pragma once

#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/features/keypoint.h"

namespace retrace {

// Options of the STAR detector: CenSurE (Agrawal, Konolige and Blas, ECCV
// 2008) as OpenCV's StarDetector builds it. Each filter is a centre-surround
// pair of "stars", an upright square plus a 45-degree square of 1.5x its
// half-size, inner star subtracted from the ring around it. Krajnik et al.
// (RAS 2017) found its keypoints the ones that best survive seasonal change
// for heading registration (STAR + GRIEF: 5.0 % error on Stromovka, against
// 12.8 % for upright SURF + BRIEF). Defaults follow OpenCV's StarDetector
// where it has one.
struct StarOptions {
  // Filters whose outer half-size is below this are used, from OpenCV's
  // series 2, 4, 6, 8, 12, 16, 22, 32, 46, 64, 90, 128, each with an inner
  // star of half its size. Every one is evaluated at every pixel, and no
  // point is detected within 1.5x the largest of the border. OpenCV: 45,
  // which keeps 2 .. 32 (a 49-px border). Must be > 2.
  int max_size = 45;
  // Minimum |mean of the ring - mean of the inner star| in grey levels.
  // OpenCV's 30 is in its own scaling; 0 keeps every extremum and lets
  // max_keypoints choose the strongest, what the heading protocol's fixed
  // feature count wants.
  double response_threshold = 0;
  // Side of the square in which a point must be the strict extremum of the
  // response (best over scales, of its sign). OpenCV: 5. Odd, >= 3.
  int suppress_nonmax_size = 5;
  // Edge rejection, like SURF's and SIFT's: the second-moment matrix of the
  // response's gradient around the point, over a window as large as the
  // filter, must not be elongated: (trace^2 / det) below this. OpenCV: 10.
  double line_threshold_projected = 10;
  // The same test on where the winning scale equals the point's, so a ridge
  // of one scale is caught even where the response is flat. OpenCV: 8.
  double line_threshold_binarized = 8;
  // Keep at most this many keypoints, the strongest by |response|; 0 = all.
  int max_keypoints = 0;

  // OK, or InvalidArgument naming the field that is out of range and why.
  Status Check() const;
  // Distance from the border inside which no point is detected.
  int Border() const;
};

struct StarDetectionStats {
  Status status;
  int keypoints = 0;       // returned
  int extrema = 0;         // strict extrema above the threshold
  int rejected_lines = 0;  // of those, removed as edges
  int dropped_by_cap = 0;  // removed by max_keypoints
  double milliseconds = 0;
};

// Keypoints come back sorted by descending |response| (ties by y, then x).
// Keypoint fields: x, y integer pixel positions (no sub-pixel fit, as in
// OpenCV); size = side of the outer upright square of the winning filter
// (2n + 1 for half-size n); response = |ring mean - inner mean|;
// laplacian = +1 for a dark blob (inner darker than its ring), -1 for a
// bright one; octave 0; angle -1 (upright). Sizes compare within this
// detector only, not with Fast-Hessian's. Reuses its buffers across frames
// of one size. Not thread-safe.
class StarDetector {
 public:
  explicit StarDetector(StarOptions options = {});
  ~StarDetector();
  StarDetector(StarDetector&&) noexcept;
  StarDetector& operator=(StarDetector&&) noexcept;

  const StarOptions& options() const;

  // From an 8-bit grey, BGR or BGRA image. An image smaller than twice the
  // border yields no keypoints and an OK status. On error *keypoints is
  // empty and stats.status says why.
  StarDetectionStats Detect(const cv::Mat& image, std::vector<Keypoint>* keypoints);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

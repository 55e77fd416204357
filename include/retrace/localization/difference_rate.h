#pragma once

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

struct DifferenceRateOptions {
  // Side of the thumbnails D is computed on. The paper correlates whole
  // images; on 640x480 that costs ~1 ms per pair and is dominated by
  // texture that flight shifts by a few pixels, so retrace downsamples
  // (area averaging) first. 64x48 keeps the layout of a scene and makes D
  // about 10 us. Must be >= 8 each way.
  int thumbnail_width = 64;
  int thumbnail_height = 48;
  Status Check() const;
};

// The grey, area-downsampled image D compares: 32-bit float, size from the
// options. Accepts 8-bit grey/BGR/BGRA.
Status MakeDifferenceThumbnail(const cv::Mat& image, const DifferenceRateOptions& options, cv::Mat* thumbnail);

// Eq. 11 of the seed paper: the normalised cross-correlation
//   D = sum R C / sqrt(sum R^2 sum C^2)
// of two same-size thumbnails (cv::matchTemplate, TM_CCORR_NORMED, no
// shift). 1 = identical up to brightness scale; it is not mean-centred,
// as in the paper, so unrelated natural images still score ~0.7-0.9.
// Returns a negative value (and says why in *status if given) when the
// thumbnails differ in size or type.
double DifferenceRate(const cv::Mat& reference, const cv::Mat& current, Status* status = nullptr);

}  // namespace retrace

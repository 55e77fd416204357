#pragma once

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/heading/heading_cue.h"

namespace retrace::internal {

// MakeImageCue without its refusal of an NCC term: also returns the image
// at options.scale, which that term correlates (ComputeShiftCurve).
Status MakeCueOfAnyImage(const cv::Mat& image, const ImageShiftOptions& options, ImageCue* cue, cv::Mat* small);

}  // namespace retrace::internal

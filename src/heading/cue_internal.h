#pragma once

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/heading/heading_cue.h"

namespace retrace::internal {

// MakeImageCue without its refusal of an NCC term: also leaves the image at
// options.scale in scratch->small, which that term correlates
// (ComputeShiftCurve).
Status MakeCueOfAnyImage(const cv::Mat& image, const ImageShiftOptions& options, ImageCue* cue,
                         ImageCueScratch* scratch);

// The shifts of the template's placements (dx ascending) for images whose
// scaled size is small_width x small_height, scores 0.
ShiftCurve TemplateShifts(int small_width, int small_height, const ImageShiftOptions& options);

// The orientation and sky terms, added to out->score (filled on out->dx by
// the caller: ComputeShiftCurve's NCC term, or 0). The shared arithmetic of
// ComputeShiftCurve and CompareImageCues.
Status AddCueTerms(const ImageCue& a, const ImageCue& b, const ImageShiftOptions& options, ShiftCurve* out);

}  // namespace retrace::internal

#pragma once

// The whole-image heading cue (image_shift.h) split for flight: what each
// image contributes is computed once (a keyframe's at teach time, stored in
// the route; a live frame's once per frame), so that comparing a frame with
// a keyframe costs only the correlation. ComputeShiftCurve is the same
// arithmetic on two images at once; CompareImageCues on cues made from
// those images gives the same curve, and on a stored (quantized) keyframe
// cue nearly the same (tested; `eval heading --stored-cue` measures it).

#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/heading/image_shift.h"
#include "retrace/heading/orientation_shift.h"

namespace retrace {

// What one image gives the cue's orientation and sky terms (its intensity
// NCC term needs both images: a cue carries none).
struct ImageCue {
  int image_width = 0;  // the image it was made from
  int image_height = 0;
  int small_width = 0;  // that image at ImageShiftOptions::scale
  int small_height = 0;
  OrientationGrid grid;     // at orientation_scale (ComputeOrientationGrid)
  std::vector<double> sky;  // SkyColumnProfile at scale
  bool empty() const { return grid.bins.empty(); }
};

// `image`: an 8-bit grey or colour image. Refused when the options carry an
// NCC term (ncc_weight > 0) or the image is too small for the cue.
Status MakeImageCue(const cv::Mat& image, const ImageShiftOptions& options, ImageCue* cue);

// The working buffers of MakeImageCue, for a caller making one cue per
// frame (see OrientationScratch): the same cue, without fresh pages.
struct ImageCueScratch {
  cv::Mat gray, small, half;
  OrientationScratch orientation;
};
Status MakeImageCue(const cv::Mat& image, const ImageShiftOptions& options, ImageCue* cue, ImageCueScratch* scratch);

// The cue's curve between `a` (searched: the keyframe) and the centre of
// `b` (the live frame), dx = x_b - x_a in pixels of the full images, as
// ComputeShiftCurve(image_a, image_b). Both cues must come from images of
// one size made with these options.
Status CompareImageCues(const ImageCue& a, const ImageCue& b, const ImageShiftOptions& options, ShiftCurve* out);

// True when cues made with `a` and with `b` hold the same values (the
// scales, the orientation cells and the sky thresholds agree; weights and
// template sizes only matter when comparing).
bool SameCueLayout(const ImageShiftOptions& a, const ImageShiftOptions& b);

// The stored form, about (image_width / 8) x (image_height / 8) x bins
// bytes (31 KB at 640x360): cell values quantized to 8 bits over [0, 1.5]
// (a cell is at most 1.5 x its block norm: see ComputeOrientationGrid),
// the sky profile exact, and the options the cue depends on, so that a
// cue made with other options is refused rather than compared.
Status EncodeImageCue(const ImageCue& cue, const ImageShiftOptions& options, std::vector<std::uint8_t>* bytes);
// Validates everything it reads (sizes against the byte count and sane
// bounds, the options against `options`): CorruptData for damaged bytes,
// FailedPrecondition for a cue made with other options.
Status DecodeImageCue(std::span<const std::uint8_t> bytes, const ImageShiftOptions& options, ImageCue* cue);

}  // namespace retrace

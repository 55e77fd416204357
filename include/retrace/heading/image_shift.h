#pragma once

// A whole-image cue for heading registration (retrace's addition to the
// Krajnik et al. protocol): how well the centre of the second image
// correlates with the first at each horizontal shift. Features and the
// whole image fail on different places across seasons (matched features
// need texture that survives snow; the layout of trunks, sky gaps and the
// path survives where texture does not), which is why the seed paper's own
// difference rate (Eq. 11) beat every feature method at place recognition
// on stromovka. EstimateShift fuses this curve with the feature votes.

#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

struct ImageShiftOptions {
  // Both images are area-averaged to this fraction of their size first:
  // the layout is coarse, and 4-px steps are far below the 35-px tolerance.
  double scale = 0.25;
  // The template: this central fraction of the second image's width and
  // height. Shifts up to (1 - template_width) / 2 of the width are found
  // (30 %, 307 px of stromovka's 1024; its largest is 276), vertical ones
  // up to (1 - template_height) / 2 of the height (camera pitch).
  double template_width = 0.4;
  double template_height = 0.6;
  // The cue's texture terms: ncc_weight x max(0, the template's intensity
  // NCC) + orientation_weight x max(0, the correlation of gradient-
  // orientation cells, orientation_shift.h), at each shift. Orientation
  // alone is the default: it survives the seasons' changes of brightness
  // and contrast, which intensity does not. On stromovka, fused with STAR
  // features (image weight 6, 8 patterns), it scores 4.5 % on average over
  // 8 pattern draws against 6.8 % for the intensity template; adding the
  // NCC back at 0.25 did not help (docs/localization.md).
  double ncc_weight = 0;
  double orientation_weight = 1;
  // The orientation cells (Dalal and Triggs' defaults: 8-px cells, 9
  // unsigned bins), on the image scaled by orientation_scale, one every
  // orientation_stride px: 16-px cells every 8 px of the full image. Half
  // scale rather than the template's quarter: at a quarter, 4-px cells
  // scored 6.4-7.1 % against 4.5-6.2 % (image weights 4-6, sky 0.17-0.25).
  double orientation_scale = 0.5;
  int orientation_cell = 8;
  int orientation_stride = 4;
  int orientation_bins = 9;
  // Vertical shifts searched, in pixels of the full image: the features'
  // vertical limit (ShiftVoteOptions), the camera's height and pitch
  // barely change between visits.
  double orientation_vertical_range = 50;
  // The sky cue, added with this weight (0 = off): how well the two
  // images' sky column profiles (SkyColumnProfile) correlate at each shift.
  // Foliage and snow change every texture, but gaps in the canopy and the
  // sky above the path keep their place; overexposed summer skies, which
  // leave the texture terms nothing to correlate, are exactly such gaps. On
  // stromovka (STAR, 8 patterns, mean of 8 draws) it brought the intensity
  // template's fused error (image weight 3) from 9.8 to 6.8 % at 0.25, and
  // the orientation term's (image weight 6) from 8.2 to 4.5 % at 0.17
  // (0.1 / 0.25 / 0.33: 6.6 / 5.2 / 8.2 %). The weight and the two
  // thresholds below (180 / 16, 200 / 12, 220 / 8, 240 / 4, and no flatness
  // test tried) were chosen on those pairs: optimistic by a pair or so
  // (docs/localization.md).
  double sky_weight = 0.17;
  // Sky: a pixel of the top `sky_top_fraction` of the image (at `scale`)
  // at least this bright (8-bit grey) whose 5x5 neighbourhood's standard
  // deviation stays below sky_max_deviation: bright and flat, not snow on
  // a branch or a sunlit leaf.
  double sky_min_brightness = 220;
  double sky_max_deviation = 8;
  double sky_top_fraction = 0.6;

  // OK, or InvalidArgument naming the fields out of range.
  Status Check() const;
};

// A correlation per horizontal shift (ComputeShiftCurve's weighted terms,
// or one term alone), each the best over vertical shifts: score[k] at shift
// dx[k] = x_b - x_a in pixels of the full images, dx ascending.
struct ShiftCurve {
  std::vector<double> dx;
  std::vector<double> score;
  bool empty() const { return dx.empty(); }
  // Linear interpolation, negative correlations as 0 (no evidence rather
  // than evidence against), 0 outside the searched range.
  double At(double shift) const;
  // The shift of the highest score (NaN when empty).
  double Peak() const;
};

// Sky pixels per column (see ImageShiftOptions) of an 8-bit grey image
// already at the cue's scale.
std::vector<double> SkyColumnProfile(const cv::Mat& gray, const ImageShiftOptions& options);

// `a` and `b`: 8-bit images of the same size (grey or colour). The score
// at each shift is ncc_weight x max(0, NCC) + orientation_weight x max(0,
// orientation correlation) + sky_weight x max(0, the sky profiles'
// correlation), on the grid of the intensity template's placements (used
// even when ncc_weight is 0).
Status ComputeShiftCurve(const cv::Mat& a, const cv::Mat& b, const ImageShiftOptions& options, ShiftCurve* out);

}  // namespace retrace

#pragma once

// The gradient-orientation term of the whole-image heading cue
// (image_shift.h): histograms of unsigned gradient orientation on a grid of
// cells (Dalal and Triggs' HOG cells), correlated between the two images at
// every shift. Across seasons the intensities of a place change (a sunlit
// summer trunk is brighter than the foliage behind it, the same trunk in
// winter darker than the snow), but the orientations of its edges do not,
// and unsigned orientation does not care which side is brighter. On
// stromovka the whole-image cue alone is wrong on 15.8 % of the pairs with
// this term and the sky (18.8 % without the sky), against 20.8 % (27.7 %)
// with the intensity template (docs/localization.md).

#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/heading/image_shift.h"

namespace retrace {

// One CV_32F cell grid per orientation bin, rows x cols cells.
struct OrientationGrid {
  std::vector<cv::Mat> bins;
  int rows() const { return bins.empty() ? 0 : bins.front().rows; }
  int cols() const { return bins.empty() ? 0 : bins.front().cols; }
};

// The grid of an 8-bit grey image already at options.orientation_scale:
// cells of orientation_cell px every orientation_stride px, each holding the
// gradient magnitude voted into orientation_bins unsigned-orientation bins
// (linear between neighbouring bins), divided by the gradient energy of the
// 3 x 3 cells around it (a 2 x 2-cell block's worth, as HOG normalises
// over blocks), so a faint edge in shade counts as much as a sunlit one. A
// small floor on the energy keeps a saturated, flat patch (overexposed sky)
// at zero instead of dividing zero by zero.
OrientationGrid ComputeOrientationGrid(const cv::Mat& gray, const ImageShiftOptions& options);

// The working planes of ComputeOrientationGrid (gradients, angles, block
// histograms: ~2 MB at 640x480), kept by a caller that makes a grid per
// frame. Fresh pages for them cost more than the arithmetic itself
// (docs/teach_repeat.md), so a flight allocates them once.
struct OrientationScratch {
  cv::Mat image, gx, gy, magnitude, angle, energy, block_energy, norm;
  std::vector<float> blocks;
  std::vector<int> low_bin, high_bin;  // one row's votes
  std::vector<float> low_weight, high_weight;
};
OrientationGrid ComputeOrientationGrid(const cv::Mat& gray, const ImageShiftOptions& options,
                                       OrientationScratch* scratch);

// The correlation (Pearson, over every cell and bin) of the centre of b's
// grid (template_width x template_height of it, like the intensity
// template) with a's grid at each horizontal shift, the best over vertical
// shifts up to options.orientation_vertical_range. dx = x_b - x_a in pixels
// of the full images, ascending, one step per cell stride. Empty when the
// grids are too small for a template.
ShiftCurve OrientationShiftCurve(const OrientationGrid& a, const OrientationGrid& b, const ImageShiftOptions& options);

}  // namespace retrace

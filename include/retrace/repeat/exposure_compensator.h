#pragma once

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

// What a repeat frame's brightness and feature count are compared with:
// the keyframe it should look like (or the route's means while
// relocalizing). 0 = unknown.
struct ExposureReference {
  double mean_intensity = 0;    // the whole keyframe's mean grey level
  double ground_intensity = 0;  // its lower half's (GroundIntensity, core/image.h); 0 before route schema 5
  int features = 0;             // how many features it has
  // The light starved the last frame before relocalizing (it was
  // equalized): the route's mean feature count, the only reference while
  // relocalizing, rarely calls a hazy frame starved, yet its plain
  // features match nothing the equalized ones did a moment before.
  bool starved_light = false;
};

// Which part of the frame a gain is chosen to match.
enum class ExposureRegion {
  kWholeFrame,
  // The lower half (GroundIntensity), where a forward camera sees the
  // ground: at dusk the sky stays bright while the ground falls to a
  // quarter, so the whole frame's mean leaves the ground half as bright as
  // at teach. Routes without the stored ground level fall back to the
  // whole frame.
  kGround,
};

// "ground", "whole-frame": for flags and reports.
const char* ExposureRegionName(ExposureRegion region);

// A frame whose mean grey level differs from the keyframe it should look
// like by more than `tolerance` is scaled to match its `region` before
// features are extracted, the gain clamped to [1 / max_gain, max_gain]. The Hessian
// response grows with the square of the contrast, so a frame 25 % darker
// than at teach loses almost half its response and many of its features at
// the same threshold; BRIEF itself does not mind a gain.
//
// A frame that, so scaled, still has fewer than `equalize_below` x the
// keyframe's features is starved (dusk, haze: docs/simulator.md, "Dusk and
// haze"): its features are extracted again from the frame locally
// equalized (CLAHE). BRIEF compares pixels of one patch, which a local
// monotonic stretch leaves mostly in order, so the equalized frame's
// features still match the keyframe's; a frame that is not starved is
// never equalized, because there the extra features dilute Algorithm 1's
// distance filter (mean of all candidates) and cost matches.
struct ExposureOptions {
  bool enabled = true;
  ExposureRegion region = ExposureRegion::kGround;
  double tolerance = 0.05;
  // Dusk (half the exposure, the sun 8 degrees high) leaves flat ground at
  // 0.23 of its taught level in the simulator: a gain of 4.4 brings it
  // back, which the earlier 2 could not.
  double max_gain = 5.0;
  double equalize_below = 0.7;  // 0 = never equalize
  // CLAHE's clip limit bounds the local stretch to about this slope: 2
  // doubles a flat tile's contrast without lifting its noise the way
  // OpenCV's default of 40 would.
  double equalize_clip_limit = 2.0;
  int equalize_tiles = 8;  // tiles across and down
  Status Check() const;
};

class ExposureCompensator {
 public:
  explicit ExposureCompensator(ExposureOptions options = {}) : options_(options) {}
  // `image` (8-bit grey), or it scaled towards the reference into this
  // object's buffer (valid until the next call). An unknown reference or a
  // black frame leaves the image as it is. *gain is what was applied.
  const cv::Mat& Apply(const cv::Mat& image, const ExposureReference& reference, double* gain);
  // Whether a frame with `features` features is starved against the reference.
  bool Starved(int features, const ExposureReference& reference) const;
  // `image` locally equalized, into this object's buffer (valid until the
  // next call).
  const cv::Mat& Equalize(const cv::Mat& image);

 private:
  ExposureOptions options_;
  cv::Mat compensated_;
  cv::Mat equalized_;
};

}  // namespace retrace

#pragma once

#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/match_filter.h"

namespace retrace {

// How far the vehicle is beside the taught path, from the end keyframe's
// matches alone (issue 18, part 4: the funnel lane steers the heading, and
// a vehicle flying parallel to the taught path with the taught heading sees
// its far features where the keyframe saw them, so yaw never takes an
// offset back).
//
// Where a matched point lies on the ground in front (below the image
// centre of a level camera), its row in the keyframe gives its depth,
// Z = f h / (y - c_y), h the height above the ground, and its column its
// bearing, so its place (X, Z) in the keyframe's frame. Seen from a camera
// d to the right, a short of the keyframe and turned psi, its bearing is
// atan2(X - d, Z + a) - psi. The three are fitted to the bearings of the
// ground points (Gauss-Newton from zero, then again without the points the
// fit explains worst); d is the offset. No depth, no map: the focal length
// is the one the funnel lane's gamma1 comes from (the field of view).
// Points on rocks and trees above the ground read as further away than
// they are, which makes the estimate smaller than the truth, never larger.
struct LateralOffsetOptions {
  // Off by default: in the simulator the end keyframe's matches hold 0-7
  // ground points (the keypoint cap keeps the strongest responses, trees'
  // and rocks' outlines, over the ground's texture), so the estimate is
  // rarely there, and in turns it has read 0.4 m where the truth was 0.05
  // (docs/simulator.md, "Lateral offset").
  bool enabled = false;
  // Ground points: at least this far below the image centre, as a fraction
  // of the image height (the horizon's neighbourhood is too far to tell).
  double below_centre = 0.08;
  int min_points = 10;
  // Offsets beyond this are a bad fit, not a position (the corridor is 3 m).
  double max_offset_m = 4;
  // The sideways velocity that takes an offset back: gain x offset, at most
  // max_speed_mps (the AR.Drone strafes; so do multirotors under PX4 and
  // ArduPilot in body-frame velocity control).
  double gain_per_s = 0.5;
  double max_speed_mps = 0.3;
  Status Check() const;
};

struct LateralOffsetEstimate {
  bool valid = false;
  double offset_m = 0;       // d: + = the vehicle is right of the taught path
  double short_m = 0;        // a: + = the keyframe is still ahead
  double heading_deg = 0;    // psi: + = turned right of the keyframe's heading
  int ground_points = 0;     // matches below the centre: the fit's candidates
  int points = 0;            // ground points the final fit used
  double residual_px = 0;    // their RMS residual, in pixels at the centre
};

// `height_m` is the keyframe's height above the ground (its taught
// altitude, read as a sonar reads it); `focal_px` the camera's focal length
// in the keyframe's pixels.
LateralOffsetEstimate EstimateLateralOffset(const FeatureSet& current, const FeatureSet& keyframe,
                                            const std::vector<FilteredMatch>& matches, double height_m,
                                            double focal_px, const LateralOffsetOptions& options = {});

// The sideways speed (m/s, + = right) that takes the estimate back; 0 when
// it is not valid or the correction is off.
double LateralSpeed(const LateralOffsetEstimate& estimate, const LateralOffsetOptions& options);

}  // namespace retrace

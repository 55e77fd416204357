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
// What the offset is read from.
enum class LateralCue {
  // The end keyframe's ground points (above): an offset in metres. Needs
  // matches on the ground, which the simulator's ground rarely gives.
  kGroundPlane,
  // The epipole: the essential matrix of the end keyframe's matches gives
  // the direction from the vehicle to the place the keyframe was taken, so
  // the offset as a fraction of the distance still to go (d / a), without
  // a depth or a scale. Flying along that direction arrives at the
  // keyframe; the sideways speed is that fraction of the forward speed.
  // The near features' parallax is what carries it, so it is read from
  // the matches before the homography stage (which keeps those that move
  // as the distant scene does), and refused when the parallax left after
  // taking the rotation out is below min_parallax_px for all but a few
  // (fewer than min_points: all far, the direction is then unobservable).
  kEpipole,
};

// "ground-plane", "epipole": the names the CLI takes.
const char* LateralCueName(LateralCue cue);

struct LateralOffsetOptions {
  // On by default, with the epipole (`cue`): over the simulator's drawn
  // routes it completed 7 of the 10 tuning seeds where yaw alone completed
  // 1, and 5 of the 10 held out where yaw alone completed none
  // (docs/simulator.md, "Lateral offset from the epipole").
  bool enabled = true;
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
  // kGroundPlane needs ground matches, which the simulator's ground seldom
  // gives (0-7 per keyframe: docs/simulator.md, "Lateral offset").
  LateralCue cue = LateralCue::kEpipole;
  // kEpipole: the essential matrix's RANSAC threshold (pixels of a
  // keyframe-sized image), the parallax that makes a point a near one
  // (min_points of them are needed), the share of the way to the keyframe's direction that the
  // sideways speed takes (1: straight at it; the funnel lane's yaw turns
  // towards it too), and the largest d / a believed: beyond it (30
  // degrees) the fit is a bad one, or the keyframe is beside the vehicle.
  double epipole_ransac_px = 1.0;
  double min_parallax_px = 3.0;
  double epipole_gain = 0.7;
  double max_offset_ratio = 0.6;
  // The five-point RANSAC's most draws, and the share of the matches its
  // model must explain. A draw costs about 0.12 ms (bench/lateral_bench.cc),
  // and OpenCV's 1000 let a frame of mostly wrong matches (a changed light:
  // 8 left after the homography) take 50-120 ms, more than a 50 Hz loop
  // has. 100 draws find the direction among 150 matches of which 40 % are
  // right in 13 ms; with fewer right ones they may settle on a chance model
  // (25 % right: d / a 0.13 for 0.25, explaining 26 % of the matches),
  // which the share refuses (docs/simulator.md, "A bounded RANSAC").
  int epipole_max_draws = 100;
  double epipole_min_inlier_share = 0.3;
  Status Check() const;
};

// Why an estimate is not valid, so a flight's log can say where the
// correction falls silent and for what (kNone: it is valid).
enum class LateralRefusal {
  kNone,
  // The correction is off, or nothing to judge (not tracking, no focal
  // length, no height).
  kNotJudged,
  // Fewer matches, or ground points, than min_points.
  kFewMatches,
  // No fit: no essential matrix, a degenerate set, or Gauss-Newton failed.
  kNoModel,
  // The model explains less than epipole_min_inlier_share of the matches
  // (ground plane: fewer than min_points left after the outliers).
  kFewInliers,
  // Fewer than min_points near ones (in front and within 50 baselines, or
  // with min_parallax_px): all far, or turned on the spot, so the
  // direction cannot be seen.
  kFewNearPoints,
  // The fitted place lies past the keyframe.
  kKeyframeBehind,
  // Beyond max_offset_ratio (or max_offset_m): a bad fit, or the keyframe
  // beside the vehicle.
  kBeyondLargest,
};

// "none", "not-judged", "few-matches", ...: the names the step log writes.
const char* LateralRefusalName(LateralRefusal refusal);

struct LateralOffsetEstimate {
  bool valid = false;
  LateralCue cue = LateralCue::kGroundPlane;            // which estimator made it: which of the fields below it filled
  LateralRefusal refusal = LateralRefusal::kNotJudged;  // kNone exactly when valid
  // kGroundPlane (metres; 0 under kEpipole, which has no scale):
  double offset_m = 0;     // d: + = the vehicle is right of the taught path
  double short_m = 0;      // a: + = the keyframe is still ahead
  double heading_deg = 0;  // psi: + = turned right of the keyframe's heading (both cues)
  int ground_points = 0;   // matches below the centre: the fit's candidates
  int points = 0;          // ground points the final fit used (kEpipole: the essential matrix's inliers)
  double residual_px = 0;  // their RMS residual, in pixels at the centre
  // kEpipole: d / a (+ = right of the path, seen from the keyframe's
  // heading), and the inliers whose parallax, once the rotation is out, is
  // at least min_parallax_px: the near points that carry the direction.
  double offset_ratio = 0;
  int parallax_points = 0;
};

// `height_m` is the keyframe's height above the ground (its taught
// altitude, read as a sonar reads it); `focal_px` the camera's focal length
// in the keyframe's pixels.
LateralOffsetEstimate EstimateLateralOffset(const FeatureSet& current, const FeatureSet& keyframe,
                                            const std::vector<FilteredMatch>& matches, double height_m, double focal_px,
                                            const LateralOffsetOptions& options = {});

// kEpipole's estimate from `matches` (the end keyframe's, before the
// homography: SegmentTracker::EndMatchesBeforeHomography).
LateralOffsetEstimate EstimateOffsetByEpipole(const FeatureSet& current, const FeatureSet& keyframe,
                                              const std::vector<FilteredMatch>& matches, double focal_px,
                                              const LateralOffsetOptions& options = {});

// The sideways speed (m/s, + = right) that takes the estimate back; 0 when
// it is not valid or the correction is off. An estimate of kEpipole (its
// `cue`) gives a share of `forward_mps`: a vehicle that stops to turn does
// not strafe.
double LateralSpeed(const LateralOffsetEstimate& estimate, const LateralOffsetOptions& options, double forward_mps = 0);

}  // namespace retrace

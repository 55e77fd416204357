#pragma once

#include <span>

#include "retrace/core/angles.h"
#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/match_filter.h"

namespace retrace {

// The funnel-lane 3D motion controller of the seed paper (Section 5.3,
// Eq. 12-17), after Chen and Birchfield's 2D funnel lane.
//
// Conventions (the paper fixes only the origin): image coordinates u_X to
// the right and u_Y upwards, in pixels from the image centre; headings in
// compass degrees (clockwise seen from above, as a magnetometer reports),
// so a positive correction turns right; heights in metres, up positive.
// With these, Eq. 13 and 16 give corrections with the right sign: a feature
// right of centre and further right than in the destination keyframe asks
// to turn right; one above centre and higher than in the destination asks
// to climb.
//
// Eq. 14 and 17 blend a visual term with psi_0 and Z_0, the heading and
// height taught at the segment. The per-feature terms of Eq. 13 and 16 are
// corrections relative to where the vehicle is now, while psi_0 and Z_0 are
// absolute, so retrace blends the absolute targets they imply:
//   psi_d = eta1 (psi_now + mean psi_d^(j)) + (1 - eta1) psi_0   (on the circle)
//   Z_d   = eta2 (Z_now   + mean Z_d^(j))   + (1 - eta2) Z_0
// which is Eq. 14 and 17 with the visual term read as a target. With no
// matched features only the sensor terms remain (psi_0, Z_0): the paper's
// recovery behaviour.
struct FunnelLaneOptions {
  // eta1, eta2 of Eq. 14, 17: trust in vision against the magnetometer /
  // altimeter. Paper: 0.5 each. In [0, 1].
  double eta1 = 0.5;
  double eta2 = 0.5;
  // gamma1 of Eq. 13, degrees per pixel; 0 = from the field of view: the
  // camera's diagonal field of view divided by the image diagonal in pixels.
  double gamma1_deg_per_px = 0;
  // gamma2 of Eq. 16, metres per pixel; 0 = the lateral size of one pixel
  // at nominal_depth_m: nominal_depth_m x tan(gamma1).
  double gamma2_m_per_px = 0;
  // AR.Drone 2.0 front camera: about 92 degrees diagonal.
  double diagonal_fov_deg = 92;
  // Typical distance of the landmarks the drone steers by; only used to
  // derive gamma2.
  double nominal_depth_m = 5;
  Status Check() const;
};

// What the controller decided for one frame.
struct FunnelLaneCommand {
  Status status;
  double desired_heading_deg = 0;  // psi_d, compass degrees in [0, 360)
  double desired_height_m = 0;     // Z_d
  // The visual parts before blending: mean psi_d^(j) (degrees, + = turn
  // right) and mean Z_d^(j) (metres, + = climb).
  double visual_heading_correction_deg = 0;
  double visual_height_correction_m = 0;
  int features = 0;  // N of Eq. 14, 17
  // Features that violated a lane constraint (non-zero term), per axis.
  int heading_votes = 0;
  int height_votes = 0;
};

// Eq. 12 and 15: signed distance to the line u^C = u^E.
double FunnelSignedDistance(double u_current, double u_destination);

// Eq. 13 (and, with gamma2, Eq. 16): the correction one feature asks for,
// in units of gamma.
double FunnelFeatureTerm(double u_current, double u_destination, double gamma);

// Eq. 14 as retrace reads it (see above): the desired heading from the
// current one, a visual correction (degrees, + = turn right) trusted with
// eta1, and the taught psi_0. Also the blend for a visual correction that
// is not the funnel lane's (the whole-image heading cue, repeat/).
double BlendHeadingDegrees(double heading_now_deg, double visual_correction_deg, double psi0_deg, double eta1);

class FunnelLaneController {
 public:
  explicit FunnelLaneController(FunnelLaneOptions options = {});

  const FunnelLaneOptions& options() const { return options_; }

  // `matches` pair current features with features of the destination
  // keyframe I_{s+1} (Algorithm 3, line 12). heading_now_deg / height_now_m
  // are the vehicle's magnetometer and altimeter readings; psi0 / z0 the
  // taught ones for the segment. Non-finite telemetry is an error.
  FunnelLaneCommand Compute(const FeatureSet& current, const FeatureSet& destination,
                            std::span<const FilteredMatch> matches, double heading_now_deg, double height_now_m,
                            double psi0_deg, double z0_m) const;

  // gamma1 and gamma2 in use for an image of this size.
  double Gamma1(int width, int height) const;
  // The focal length gamma1 implies: one pixel at the centre subtends gamma1.
  double FocalLengthPx(int width, int height) const;
  double Gamma2(int width, int height) const;

 private:
  FunnelLaneOptions options_;
};

}  // namespace retrace

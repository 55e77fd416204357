#pragma once

#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/localization/match_filter.h"

namespace retrace {

// A climb or descent the teacher flew on the spot, and how the repeat flies
// it. The views of such a segment differ in height only, which neither
// reach test sees (the sizes and the spread of the features do not change),
// so the vehicle creeps forward waiting for them and arrives beside the
// next leg (docs/simulator.md, "Climbs on the spot judged by height").
// What the route holds to tell such a segment from a climb flown while
// moving is its two keyframes: taken from one
// spot, their matched features sit at the same columns; from two spots a
// few tenths of a metre apart, the near ones have moved sideways more than
// the far ones. The taught climb rate alone cannot tell (keyframes cut a
// climb flown forward into short segments, and the altimeter's noise over a
// short segment reads as a fast climb): on the drawn routes most segments
// taught faster than SpeedPolicyOptions::climb_in_place_rate_mps were not
// on the spot.
//
// A segment taught on the spot by both tests is flown as the pilot flew
// it: hovering (no forward or sideways speed), its height aimed at the end
// keyframe's (not the segment's mean, which holds the vehicle half-way up),
// and its end keyframe reached once the altimeter says so, or once the
// vehicle has hovered there longer than max_hold_s beyond the segment's
// taught time (an altimeter the funnel lane's height term keeps just short
// of the keyframe must not hold the vehicle there for good).
struct ClimbOnTheSpotOptions {
  // The end keyframe counts as reached once the altimeter, in the teach's
  // terms (less the learnt bias), is within this of its taught altitude,
  // or past it: 0.1 m is 2 sigma of the simulator's altimeter. 0 = off:
  // such segments are flown as any climb taught fast (creeping, judged by
  // the views). On the tuning routes hovering cut the creep in such
  // climbs to about a third, and the cross-track error near them with it
  // (docs/simulator.md, "Climbs on the spot told by their views, and
  // hovered").
  double height_within_m = 0.1;
  // The view test: the segment's two keyframes matched against each other
  // through Algorithm 1's chain, and HorizontalParallax of the matches at
  // most this fraction of the image width (0.001: 0.64 px at 640) over at
  // least min_matches: between what the tuning routes' still segments
  // and those flown 0.3 m or more forward read (docs/simulator.md).
  double max_parallax = 0.001;
  int min_matches = 20;
  // Teach-clock seconds beyond the segment's taught duration after which a
  // hover counts as done whatever the altimeter says.
  double max_hold_s = 4;
  Status Check() const;
};

// How far the matches' horizontal displacements (current minus reference)
// spread about their median: the mean absolute deviation, as a fraction of
// the current image's width. A yaw, a sideways shift of the whole view, or
// a change in height alone moves every match by the same number of columns
// (the median takes it out: ~0); forward or sideways motion moves near
// features more than far ones. 0 without matches.
double HorizontalParallax(const FeatureSet& current, const FeatureSet& reference,
                          const std::vector<FilteredMatch>& matches);

// Which segments were taught climbing on the spot by their keyframes'
// views, judged once per segment on first asking (a match of two
// keyframes, about a millisecond) so that loading a route stays quick.
class ClimbOnTheSpot {
 public:
  ClimbOnTheSpot() = default;
  // `filter`: the chain the keyframes are matched through (the localizer's).
  ClimbOnTheSpot(ClimbOnTheSpotOptions options, MatchFilterOptions filter, int segments);
  bool enabled() const { return options_.height_within_m > 0; }
  // Whether segment s's keyframes were taken from one spot (the caller
  // knows it was taught climbing fast). False when off, and when the
  // keyframes cannot be read or matched.
  bool TaughtStill(const KeyframeSet& keyframes, int s);
  // Whether a climb (or descent) from `start_m` to `end_m`, the keyframes'
  // taught altitudes, has reached `height_m` (height_within_m).
  bool HeightReached(double height_m, double start_m, double end_m) const;
  // Whether a hover of `seconds_in_segment` (teach clock) has outlasted the
  // segment's `taught_seconds` by max_hold_s.
  bool HoldOver(double seconds_in_segment, double taught_seconds) const;
  const ClimbOnTheSpotOptions& options() const { return options_; }

 private:
  bool JudgeStill(const KeyframeSet& keyframes, int s) const;

  ClimbOnTheSpotOptions options_;
  MatchFilterOptions filter_;
  std::vector<signed char> still_;  // per segment: -1 not judged yet, 0, 1
};

}  // namespace retrace

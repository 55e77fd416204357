#pragma once

#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/match_filter.h"
#include "retrace/repeat/route_odometer.h"

namespace retrace {

// A keyframe is reached when the mean size ratio of the matched features
// (current / keyframe) reaches size_ratio for `frames` frames in a row:
// features grow as the vehicle approaches and equal the keyframe's at its
// position (the seed paper's Algorithm 2 reasoning).
struct ReachOptions {
  double size_ratio = 0.97;
  int frames = 2;
  // ... judged only on at least this many matches: on a handful the mean
  // ratio is noise, and under changed light (few matches) a reach every
  // other frame once carried the estimate 36 segments ahead in 2 s.
  int min_matches = 15;
  // Within the route, reaching a segment's end keyframe this way also
  // advances to the next segment (localization alone lags where the route
  // turns on the spot, since the next keyframes look elsewhere).
  bool advance_on_reach = true;
  // The route's last keyframe is where the vehicle stops, and the mean size
  // ratio cannot place it: in a deep scene the distant features, whose size
  // barely changes, hold it near size_ratio metres before the keyframe
  // (docs/simulator.md, "An honest end"). What places it is where the near
  // features are: before the keyframe they sit nearer the image centre
  // than the keyframe saw them, past it further out. The end is reached
  // when their SignedExpansion has come up to this for `frames` frames:
  // zero, less 0.5 px at 640. The margin is wider than keypoint rounding
  // (0.13 px) because past the keyframe the expansion can fall again: the
  // near features that would show it leave the image first. On drawn
  // routes' last legs it peaked at -0.0002 and, at -0.0005 asked, at
  // -0.00004 for a single frame, and both flights went on 2.4-4.8 m past
  // the end (docs/simulator.md, "Where the last keyframe's expansion
  // peaks", and "The last keyframe's margin, widened").
  // (It replaced a rule on the parallax's size, which fires up to a metre
  // early where near features are few, and never where the vehicle passes
  // the keyframe aside: docs/simulator.md.)
  double final_expansion = -0.0008;
  // ... where the size ratio has also come up to size_ratio; or, whatever
  // the size ratio, once the expansion is at least this: the vehicle is
  // past the keyframe. Under a changed light (dusk, haze) the matched
  // features' mean size ratio stays at 0.92-0.96 past the end, and the
  // vehicle flew on 10 m beyond it (docs/simulator.md, "Dusk and haze").
  // Positive, so that it never fires before the keyframe, where the
  // expansion is negative.
  double final_past_expansion = 0.0005;
  // Also judge a keyframe where the route then turns on the spot (the next
  // segment taught turning faster than SensorTargetOptions::turn_rate_dps)
  // by its matches' SignedExpansion: there the size ratio can stay below
  // size_ratio while the vehicle flies past the keyframe, and it then
  // turns late, beside the taught path (docs/simulator.md, "A reach test
  // before turns on the spot"), where it must have come up to
  // before_turn_expansion: the final keyframe's margin when this rule was
  // chosen, kept since the rule was not flown again with the wider one.
  bool expansion_before_turns = true;
  double before_turn_expansion = -0.0002;
  // ... and there the size ratio's rule counts only where the expansion
  // is at least this: the near features have come most of the way out.
  // Deep scenes hold the mean size ratio near 0.96 over the last 4 m
  // before such a keyframe, so the size rule fires on its noise, up to
  // 4 m early, and the vehicle turns before the corner; the expansion
  // rises steadily over those metres, to about -0.001 at the keyframe
  // (docs/simulator.md, "Early reaches before turns"). Only where the
  // segment was taught flying forward: turning or climbing on the spot,
  // the expansion says nothing of progress. -1 = no gate.
  double before_turn_size_gate = -0.002;
  // A keyframe before a turn on the spot also counts as reached once the
  // vehicle has flown towards it, since it last entered the segment, this
  // many times as far as the teacher could have in the segment's taught
  // time (the commanded speed integrated, against the teacher's speed).
  // Neither view test may fire where the keyframe was taught turning out
  // of the leg, and the vehicle then flies on past the corner: on a drawn
  // route 4 m past a segment taught in 1.5 s (docs/simulator.md, "A bound
  // on the approach to a turn"). The teacher slows into a turn, so its
  // speed over-states the distance and the bound errs late. 0 = off.
  double approach_overdue_after = 2;
  // The final keyframe counts as reached only once the vehicle has flown,
  // since the last place the route fixes (RouteOdometer: a turn or climb
  // taught on the spot, or where tracking began), at least this fraction
  // of the teacher's distance from there to the end, by its own ground
  // speed (without one, the views alone judge). Along a deep straight
  // last leg the tracker can run segments ahead of the vehicle, and the
  // expansion's noise then meets final_expansion metres short; dead
  // reckoning errs by a few percent of a leg, the views by segments.
  // 0.9: below 1 for the odometer's scale error and for where the last
  // fix really was (the vehicle leaves a turn up to a metre or two from
  // the teacher's place). On the drawn routes every flight that ended at
  // its end had flown at least 0.94 of the way, and a false finish 3 m
  // short 0.77 (docs/simulator.md, "A bound on the last leg"). 0 = off.
  double final_after_flown = 0.9;
  Status Check() const;
};

// Whether the matches have spread out from the image centre past where the
// keyframe saw them: the mean over matches of (d - median d) . sign(k - c),
// horizontally and vertically, d = current minus keyframe position, k the
// keyframe position, c the image centre; as a fraction of the width.
// Approaching a keyframe, near features move outward towards where the
// keyframe saw them: negative before it, about 0 at it, positive past it.
// A sideways offset shifts them all one way, which cancels over the two
// halves of the image; a heading error shifts all alike, which the median
// takes out. Matches within a tenth of the width of the centre, whose side
// is unclear, are left out. 0 without matches.
double SignedExpansion(const FeatureSet& current, const FeatureSet& keyframe,
                       const std::vector<FilteredMatch>& matches);

// Mean of current / keyframe size over the matches: < 1 while the vehicle
// is still before the keyframe, 1 at it. The mean, not the median: sizes
// come in coarse steps, and the median of step-rounded ratios sits at 1
// long before the keyframe. 0 without matches.
double MeanSizeRatio(const FeatureSet& current, const FeatureSet& keyframe, const std::vector<FilteredMatch>& matches);

class ReachDetector {
 public:
  explicit ReachDetector(ReachOptions options = {}) : options_(options) {}
  // One frame's evidence; true once the keyframe counts as reached (then
  // the count starts again). The route's final keyframe is judged on its
  // matches' SignedExpansion instead of the size ratio's count.
  bool Update(double size_ratio, int matches);
  // `flown`: the odometer's reading; a frame short of final_after_flown
  // of the way never counts towards the reach.
  bool UpdateFinal(double size_ratio, int matches, double expansion, const RouteOdometerReading& flown = {});
  // Whether the vehicle has flown far enough for the final keyframe
  // (final_after_flown): always, without a place fix.
  bool FlownFarEnough(const RouteOdometerReading& flown) const;
  // Before a turn on the spot: the size ratio's rule (gated by the
  // expansion in a segment taught flying forward), or the expansion's.
  bool UpdateBeforeTurn(double size_ratio, int matches, double expansion, bool taught_forward = true);
  // Whether the approach to a keyframe before a turn is overdue: flown for
  // `flown_taught_seconds` (distance / the teacher's speed) towards a
  // keyframe the teacher reached in `taught_seconds`.
  bool ApproachOverdue(double flown_taught_seconds, double taught_seconds) const;
  void Reset();
  const ReachOptions& options() const { return options_; }

 private:
  // True on the `frames`-th frame in a row that reached (then counts anew).
  bool CountInARow(bool reached_this_frame);

  ReachOptions options_;
  int frames_ = 0;
};

}  // namespace retrace

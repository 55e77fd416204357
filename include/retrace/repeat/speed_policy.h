#pragma once

#include "retrace/core/status.h"

namespace retrace {

// How fast the repeat flies forward: cruise when the match count is at
// least confident_matches, down to min_speed at the lost threshold; slower
// while turning and where the route itself turned.
struct SpeedPolicyOptions {
  double cruise_speed_mps = 0.6;
  // The teacher's forward speed, for the segment tracker's teach clock
  // (MotionPrior::kTeachClock): a repeat flown faster than it was taught
  // moves through the segments faster. 0: the cruise speed, i.e. the
  // repeat keeps the teach pace.
  double taught_speed_mps = 0;
  double min_speed_mps = 0.1;  // also the speed while lost
  int confident_matches = 40;
  // Lost with the place known (RepeatOptions::place_known_start_matches):
  // the start keyframe's matches vouch for the place, not for the way
  // ahead, so the vehicle flies on at this fraction of the speed they
  // would give at the end keyframe (never below min_speed_mps): a blind
  // stretch (haze over open ground) is crossed rather than crept through.
  double place_known_speed_factor = 0.5;
  // Speed factor cos(min(turn_slowdown x heading error, 90 degrees)): 3
  // halves the speed at a 20-degree correction and stops the vehicle to
  // turn beyond 30, as the pilot did: flying on while rotating carries the
  // vehicle wide of a turn that was taught on the spot. 0 = never slow down.
  double turn_slowdown = 3;
  // Where the route itself turns, keep the teacher's pace: a segment taught
  // turning at r degrees per second is flown at max(min_turn_speed_factor,
  // 1 - r / full_turn_rate_dps) of the speed. Keyframes of a turn lie close
  // together and the localizer needs a few frames per segment to move on,
  // so flying through them at cruise speed carries the vehicle wide of the
  // corner (seen in the simulator: 2 m and 7 m overshoots that the
  // distant-feature funnel lane never takes back). 0 = off.
  double full_turn_rate_dps = 30;
  double min_turn_speed_factor = 0.2;
  // Likewise where the teacher changed height on the spot: a segment taught
  // climbing or descending faster than this is flown at
  // min_turn_speed_factor of the speed. The views of a climb in place
  // differ in height only, which the funnel lane's size ratio cannot see,
  // so a vehicle that keeps its speed there flies on past the place where
  // the route turns (seen in the simulator: a drawn route's 1.5 m descent
  // before a turn, overshot by 10 m). Climbs along a leg are slower than
  // this (the drawn routes': at most 4 m over a leg). 0 = off.
  double climb_in_place_rate_mps = 0.3;
  // A turn taught on the spot (a run of segments taught turning fast
  // enough that the speed above is at min_turn_speed_factor) is flown
  // forward for at most this many times its taught duration up to the
  // current segment's end (on the teach clock); then the vehicle turns on
  // the spot without moving on until the segment's turn is done (below).
  // The repeat turns through such segments more slowly than the pilot did
  // (the tracker needs a few frames for each), and every second at the
  // creeping speed carries it further beside the path: on the drawn routes
  // most of the worst cross-track errors came after such creeps (a
  // 160-degree hairpin: 20 s at 0.2 m/s where the pilot took 6 s, 2 m off).
  // 0 = off (docs/simulator.md, "A budget for turns on the spot").
  double turn_overdue_after = 1.5;
  // Overdue, the turn is done, and the segment's end keyframe counts as
  // reached, once the vehicle faces within this many degrees of the
  // keyframe's heading: on the spot the heading is what progress is, and a
  // vehicle beside the path may never see the keyframe's view grow (one
  // waited there, stopped, until its flight timed out).
  double turn_done_deg = 5;
  // ... or, whatever the heading, once it has turned on the spot for this
  // long past the budget: a heading never met (a compass bias not yet
  // learnt, a funnel lane that disagrees) must not hold the vehicle there
  // for good.
  double max_turn_hold_s = 5;
  Status Check() const;
};

class SpeedPolicy {
 public:
  explicit SpeedPolicy(SpeedPolicyOptions options = {}) : options_(options) {}
  // `matches` with the segment's end keyframe, `min_matches` the count
  // below which the vehicle is lost; the heading correction the controller
  // asks for and the rates at which the segment was taught turning and
  // climbing.
  double ForwardSpeed(int matches, int min_matches, double heading_correction_deg, double taught_turn_rate_dps,
                      double taught_climb_rate_mps = 0) const;
  double lost_speed() const { return options_.min_speed_mps; }
  // Lost, with `start_matches` on the segment's start keyframe vouching for
  // the place (place_known_speed_factor); the other inputs as ForwardSpeed's.
  double PlaceKnownSpeed(int start_matches, int min_matches, double heading_correction_deg, double taught_turn_rate_dps,
                         double taught_climb_rate_mps = 0) const;
  // Whether a segment taught turning at this rate is a turn on the spot:
  // fast enough that ForwardSpeed creeps.
  bool TurnsInPlace(double taught_turn_rate_dps) const;
  // Whether a segment taught climbing or descending at this rate is a
  // climb on the spot (climb_in_place_rate_mps).
  bool ClimbsInPlace(double taught_climb_rate_mps) const;
  // What is left of the forward speed (1 or 0) in a segment taught turning
  // at `taught_turn_rate_dps`, when the turn (the run of such segments it
  // is in) was taught over `taught_seconds` up to the segment's end and the
  // vehicle has spent `seconds_in_turn` of the teach clock in it.
  double TurnBudget(double taught_turn_rate_dps, double seconds_in_turn, double taught_seconds) const;
  // Whether the segment's turn is done: its budget spent and
  // `heading_to_go_deg` (to the end keyframe's heading) within
  // turn_done_deg, or max_turn_hold_s spent past the budget.
  bool TurnDone(double taught_turn_rate_dps, double seconds_in_turn, double taught_seconds,
                double heading_to_go_deg) const;
  // Taught seconds per repeat second at cruise: how fast the teach clock
  // runs for the vehicle. Slowdowns for few matches or heading errors are
  // not counted: in a turn taught on the spot the vehicle stops to rotate
  // yet still moves through the segments, so the sequential filter's
  // observation, not the commanded speed, decides those frames.
  double Pace() const {
    return options_.taught_speed_mps > 0 ? options_.cruise_speed_mps / options_.taught_speed_mps : 1.0;
  }
  const SpeedPolicyOptions& options() const { return options_; }

 private:
  SpeedPolicyOptions options_;
};

}  // namespace retrace

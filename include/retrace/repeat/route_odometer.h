#pragma once

#include <vector>

namespace retrace {

// Where the vehicle is along the route by dead reckoning: the distance it
// has flown since the last place the route itself fixes, in the teacher's
// seconds (distance / the teacher's speed: the vehicle's own ground speed,
// Telemetry::forward_speed_mps, integrated), against the teacher's seconds
// from there to the route's final keyframe. The engine counts only while
// the telemetry carries a ground speed: the commanded speed would not do,
// since wind adds to it (the simulator's wind scenario blows 1 m/s, as
// fast as the cruise) and a replayed recording never followed it.
//
// A place fix is a keyframe the vehicle is known to be at whatever the
// views say: the end keyframe of a segment taught turning or climbing on
// the spot (the vehicle hovers there, and the heading or the altimeter says
// when it is done), or the start keyframe of the segment a run was started
// at (never one a global localization chose: it may be wrong by segments,
// and a fix behind the vehicle would hold the end back). Along a
// deep straight leg the views cannot place the vehicle to a segment:
// consecutive keyframes look alike and the tracker has been seen running
// two segments (3 m) ahead, where the final keyframe's reach rule then
// fires on noise (docs/simulator.md, "A bound on the last leg").
struct RouteOdometerReading {
  int fix_keyframe = -1;       // -1: no place fixed yet
  double flown_s = 0;          // the teacher's seconds flown since the fix
  double taught_to_end_s = 0;  // the teacher's seconds from the fix to the final keyframe
};

class RouteOdometer {
 public:
  RouteOdometer() = default;
  // The teacher's seconds per segment (TaughtSegmentSeconds); a stored
  // time that is not a positive number counts as none.
  explicit RouteOdometer(const std::vector<double>& segment_seconds);
  void Reset();
  // The vehicle flew this many of the teacher's seconds (< 0 or not finite: none).
  void Fly(double teacher_seconds);
  // The vehicle is at keyframe k. Fixed there only when no place is fixed
  // yet or k lies beyond the fix: a tracker that steps back into a turn it
  // has left does not put the vehicle back there.
  void FixAt(int keyframe);
  RouteOdometerReading reading() const;

 private:
  std::vector<double> seconds_to_end_;  // per keyframe: the teacher's seconds to the final keyframe
  int fix_ = -1;
  double flown_s_ = 0;
};

}  // namespace retrace

#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/sim/world.h"

namespace retrace::sim {

// Issue 18's honest end: what a repeat must do to count as completed, not
// merely what the engine says. The engine saying "finished" away from the
// end is a false finish, and a failure.
struct CompletionCriteria {
  double end_radius_m = 1.0;  // horizontal distance from the taught end
  double end_height_m = 0.5;  // vertical
  double corridor_m = 3.0;    // never further from the taught path than this
  // The longest stretch of the taught path the vehicle may go by without
  // once coming within corridor_m of it (TaughtPathCoverage). Where a route
  // crosses itself or runs out and back, a vehicle can jump to the later
  // pass and fly on without ever leaving the corridor; what it skipped is
  // the failure the corridor cannot see (docs/simulator.md, "Shortcuts").
  // A little above 0 so that the sampling of the two paths cannot fail a
  // flight that flew every metre.
  double max_skipped_m = 2.0;
  // A flight this far off the taught path has failed (the corridor) and
  // is ended there, rather than wandering until the timeout.
  double abandon_beyond_m = 10;
  // A flight that has hovered lost this long (NavigatorOptions::
  // hover_when_lost_s; it still searches the route) has failed, and is
  // ended there: where a real one would wait for its pilot.
  double give_up_hovering_s = 60;
  Status Check() const;
};

// Which parts of the taught path a flight went by, horizontally within
// `radius_m`. Kept as the flight goes (Pass); asked at the end (Skipped).
class TaughtPathCoverage {
 public:
  // from: the taught sample the repeat starts at (a kidnapped vehicle is
  // set down mid-route, and owes nothing before it). radius_m > 0.
  TaughtPathCoverage(const std::vector<Vec3>& taught, double radius_m, std::size_t from = 0);

  void Pass(const Vec3& position);

  // The longest stretch of the taught path, along it, that was gone by:
  // not passed itself, with passed path on both sides. A stretch at the end
  // that was never reached is not counted; the end criterion judges that.
  struct Gap {
    double length_m = 0;
    double from_m = 0, to_m = 0;  // along the taught path from its start
    // The taught samples passed on either side of it (equal: no gap).
    std::size_t from_sample = 0, to_sample = 0;
  };
  Gap Skipped() const;

 private:
  std::vector<Vec3> taught_;
  std::vector<double> along_m_;  // arc length to each taught sample
  std::vector<bool> passed_;
  double radius_m_;
  std::size_t from_;
  std::optional<Vec3> last_look_;  // where Pass last looked at the taught path
};

// What a judge needs to know of a repeat flight.
struct FlightRecord {
  bool finished = false;  // the engine said it reached the end
  Vec3 stopped_at, taught_end;
  double max_cross_track_m = 0;
  TaughtPathCoverage::Gap skipped;
};

struct FlightVerdict {
  bool completed = false;
  bool finished = false;      // the engine said it reached the end
  bool false_finish = false;  // it said so outside the end's radius or height
  bool left_corridor = false;
  bool shortcut = false;            // it went by more than max_skipped_m of the route
  TaughtPathCoverage::Gap skipped;  // the longest stretch it went by; none unless it stopped at the end
  double end_error_m = 0;           // horizontal, where the vehicle stopped
  double end_height_error_m = 0;    // signed: + above the taught end
  std::string why;                  // what failed; "" when completed
};

// Judges a repeat by where it stopped, how far it ever strayed and what of
// the route it went by.
FlightVerdict JudgeFlight(const CompletionCriteria& criteria, const FlightRecord& flight);

}  // namespace retrace::sim

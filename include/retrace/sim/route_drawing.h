#pragma once

#include <cstdint>
#include <vector>

#include "retrace/sim/world.h"

namespace retrace::sim {

// Issue 18, part 2: a world seed also draws the route flown in it, so that
// a batch over seeds tries many route shapes, not one path through many
// sceneries. Waypoints are (x, y, altitude above the valley floor).
struct RouteDrawingOptions {
  double min_length_m = 150, max_length_m = 600;
  int min_legs = 4, max_legs = 12;
  double min_turn_deg = 15, max_turn_deg = 170;
  // At least one turn this sharp (a hairpin) in every route.
  double hairpin_deg = 150;
  // Climbs and descents, along a leg or in place (a waypoint straight above
  // or below the last one): at most this much at once, within the band.
  double max_climb_m = 4;
  double min_altitude_m = 1.5, max_altitude_m = 6;
  // The route stays this far inside the valley's radius.
  double valley_margin_m = 8;
  // Legs shorter than this leave the teach no room to key.
  double min_leg_m = 8;
  Status Check() const;
};

// What a drawn route must be, measured on its waypoints (tests and the
// batch report use it).
struct RouteShape {
  double length_m = 0;  // horizontal
  int legs = 0;         // horizontal legs; climbs in place are not legs
  int climbs_in_place = 0;
  double min_turn_deg = 0, max_turn_deg = 0;
  double max_climb_m = 0;
  // Where two legs that do not share a waypoint cross, and at what angle
  // (the same place seen from two headings).
  int crossings = 0;
  double widest_crossing_deg = 0;
};
RouteShape MeasureRoute(const std::vector<Vec3>& waypoints);

// Draws a route for `seed` inside a valley of `valley_radius_m`: 4-12
// legs, 150-600 m, turns of 15-170 degrees with at least one hairpin,
// climbs along legs and in place, and at least one crossing of itself at
// 30 degrees or more. The same seed gives the same route.
std::vector<Vec3> DrawRoute(std::uint64_t seed, double valley_radius_m, const RouteDrawingOptions& options = {});

}  // namespace retrace::sim

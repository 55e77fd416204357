#include "retrace/sim/route_drawing.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "retrace/core/angles.h"

namespace retrace::sim {
namespace {

constexpr double kInPlaceM = 0.5;  // closer than this horizontally: a climb in place

double Horizontal(const Vec3& a, const Vec3& b) { return std::hypot(b.x - a.x, b.y - a.y); }

double BearingDeg(const Vec3& from, const Vec3& to) {
  return WrapDegrees360(std::atan2(to.x - from.x, to.y - from.y) * 180 / M_PI);
}

// Whether segments ab and cd cross (not merely touch at an end).
bool Cross(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  auto side = [](const Vec3& p, const Vec3& q, const Vec3& r) {
    return (q.x - p.x) * (r.y - p.y) - (q.y - p.y) * (r.x - p.x);
  };
  const double d1 = side(a, b, c), d2 = side(a, b, d), d3 = side(c, d, a), d4 = side(c, d, b);
  return d1 * d2 < 0 && d3 * d4 < 0;
}

struct Leg {
  Vec3 from, to;
};

std::vector<Leg> HorizontalLegs(const std::vector<Vec3>& waypoints) {
  std::vector<Leg> legs;
  for (std::size_t i = 0; i + 1 < waypoints.size(); ++i) {
    if (Horizontal(waypoints[i], waypoints[i + 1]) >= kInPlaceM) legs.push_back({waypoints[i], waypoints[i + 1]});
  }
  return legs;
}

// One attempt: a walk of `legs` legs that turns at every waypoint and
// stays inside `radius`; empty when it ran out of room.
std::vector<Vec3> Walk(std::mt19937_64& random, const RouteDrawingOptions& o, double radius) {
  std::uniform_real_distribution<double> unit(0, 1);
  const int legs = o.min_legs + static_cast<int>(unit(random) * (o.max_legs - o.min_legs + 1) * 0.9999);
  const double longest_leg = 1.6 * radius;
  const double most = std::min(o.max_length_m, legs * longest_leg * 0.7);
  if (most < o.min_length_m) return {};
  const double length = o.min_length_m + unit(random) * (most - o.min_length_m);
  std::vector<double> lengths(static_cast<std::size_t>(legs));
  double sum = 0;
  for (double& l : lengths) sum += (l = 0.6 + 0.8 * unit(random));
  for (double& l : lengths) l = std::max(o.min_leg_m, l * length / sum);
  const int hairpin = 1 + static_cast<int>(unit(random) * (legs - 1) * 0.9999);  // before leg `hairpin`

  const double start_r = 0.5 * radius * std::sqrt(unit(random)), start_a = 2 * M_PI * unit(random);
  std::vector<Vec3> points = {{start_r * std::sin(start_a), start_r * std::cos(start_a), 0}};
  double heading = 360 * unit(random);
  for (int i = 0; i < legs; ++i) {
    double turn = 0;
    if (i > 0) {
      turn = i == hairpin ? o.hairpin_deg + unit(random) * (o.max_turn_deg - o.hairpin_deg)
                          : o.min_turn_deg + unit(random) * (o.max_turn_deg - o.min_turn_deg);
      if (unit(random) < 0.5) turn = -turn;
    }
    // The leg, or the same turn the other way, or a shorter leg: whichever
    // first stays inside the valley.
    bool inside = false;
    for (int tries = 0; tries < 6 && !inside; ++tries) {
      const double psi = (heading + (tries % 2 == 0 ? turn : -turn)) * M_PI / 180;
      const double l = lengths[static_cast<std::size_t>(i)] * (tries < 2 ? 1.0 : tries < 4 ? 0.7 : 0.5);
      const Vec3 next{points.back().x + l * std::sin(psi), points.back().y + l * std::cos(psi), 0};
      if (std::hypot(next.x, next.y) <= radius && l >= o.min_leg_m) {
        points.push_back(next);
        heading = psi * 180 / M_PI;
        inside = true;
      }
    }
    if (!inside) return {};
  }
  return points;
}

// Altitudes along the legs, and climbs in place at some waypoints (at
// least one per route).
std::vector<Vec3> AddHeights(std::mt19937_64& random, const RouteDrawingOptions& o, std::vector<Vec3> points) {
  std::uniform_real_distribution<double> unit(0, 1);
  auto clamp = [&](double z) { return std::clamp(z, o.min_altitude_m, o.max_altitude_m); };
  auto change = [&](double z, double least) {
    // A change of at least `least` (up or down, whichever the band allows).
    const double magnitude = least + unit(random) * (o.max_climb_m - least);
    const double up = clamp(z + magnitude), down = clamp(z - magnitude);
    return (unit(random) < 0.5 ? up - z >= least : z - down < least) ? up : down;
  };
  const std::size_t forced = 1 + static_cast<std::size_t>(unit(random) * static_cast<double>(points.size() - 2));
  std::vector<Vec3> out;
  double z = 2 + unit(random);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (i > 0) z = unit(random) < 0.5 ? z : change(z, 0.3);  // along the leg to here
    out.push_back({points[i].x, points[i].y, z});
    const bool interior = i > 0 && i + 1 < points.size();
    if (interior && (i == forced || unit(random) < 0.2)) {
      z = change(z, 1.0);
      out.push_back({points[i].x, points[i].y, z});
    }
  }
  return out;
}

}  // namespace

Status RouteDrawingOptions::Check() const {
  if (!(min_length_m > 0 && min_length_m <= max_length_m)) return Status::InvalidArgument("route drawing: lengths");
  if (!(min_legs >= 2 && min_legs <= max_legs && max_legs <= 64)) return Status::InvalidArgument("route drawing: legs");
  if (!(min_turn_deg >= 0 && min_turn_deg <= hairpin_deg && hairpin_deg <= max_turn_deg && max_turn_deg < 180)) {
    return Status::InvalidArgument("route drawing: need 0 <= min_turn <= hairpin <= max_turn < 180 degrees");
  }
  if (!(max_climb_m >= 1 && min_altitude_m > 0.5 && max_altitude_m - min_altitude_m >= 1)) {
    return Status::InvalidArgument("route drawing: climbs need max_climb_m >= 1 and a band of at least 1 m");
  }
  if (!(valley_margin_m >= 0 && min_leg_m > 1)) return Status::InvalidArgument("route drawing: margin and legs");
  return Status::Ok();
}

RouteShape MeasureRoute(const std::vector<Vec3>& waypoints) {
  RouteShape shape;
  const std::vector<Leg> legs = HorizontalLegs(waypoints);
  shape.legs = static_cast<int>(legs.size());
  for (std::size_t i = 0; i + 1 < waypoints.size(); ++i) {
    const double dz = std::abs(waypoints[i + 1].z - waypoints[i].z);
    shape.max_climb_m = std::max(shape.max_climb_m, dz);
    if (Horizontal(waypoints[i], waypoints[i + 1]) < kInPlaceM && dz > 0.3) ++shape.climbs_in_place;
  }
  shape.min_turn_deg = legs.size() > 1 ? 180 : 0;
  for (std::size_t i = 0; i < legs.size(); ++i) {
    shape.length_m += Horizontal(legs[i].from, legs[i].to);
    if (i > 0) {
      const double turn = std::abs(
          AngleDifferenceDegrees(BearingDeg(legs[i].from, legs[i].to), BearingDeg(legs[i - 1].from, legs[i - 1].to)));
      shape.min_turn_deg = std::min(shape.min_turn_deg, turn);
      shape.max_turn_deg = std::max(shape.max_turn_deg, turn);
    }
    for (std::size_t j = i + 2; j < legs.size(); ++j) {
      if (!Cross(legs[i].from, legs[i].to, legs[j].from, legs[j].to)) continue;
      ++shape.crossings;
      double angle =
          std::abs(AngleDifferenceDegrees(BearingDeg(legs[i].from, legs[i].to), BearingDeg(legs[j].from, legs[j].to)));
      if (angle > 90) angle = 180 - angle;
      shape.widest_crossing_deg = std::max(shape.widest_crossing_deg, angle);
    }
  }
  return shape;
}

std::vector<Vec3> DrawRoute(std::uint64_t seed, double valley_radius_m, const RouteDrawingOptions& options) {
  // A stream of its own, so that drawing the route leaves the scenery's
  // draws (rocks, trees) as they were for the seed.
  std::mt19937_64 random(seed * 0x9E3779B97F4A7C15ull + 0x726F757465ull);
  const double radius = valley_radius_m - options.valley_margin_m;
  for (int attempt = 0; attempt < 20000; ++attempt) {
    std::vector<Vec3> points = Walk(random, options, radius);
    if (points.empty()) continue;
    const RouteShape shape = MeasureRoute(points);
    if (shape.length_m < options.min_length_m || shape.length_m > options.max_length_m) continue;
    if (shape.min_turn_deg < options.min_turn_deg || shape.max_turn_deg < options.hairpin_deg) continue;
    if (shape.crossings < 1 || shape.widest_crossing_deg < 30) continue;
    return AddHeights(random, options, std::move(points));
  }
  return {};  // not reached for sound options (the tests draw hundreds of seeds)
}

}  // namespace retrace::sim

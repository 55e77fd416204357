#include "retrace/sim/world.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "retrace/sim/route_drawing.h"

namespace retrace::sim {
namespace {

std::uint64_t Hash(std::int64_t x, std::int64_t y, std::uint64_t seed) {
  std::uint64_t h = seed ^ (static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull) ^
                    (static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full);
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return h;
}

double Smooth(double t) { return t * t * (3 - 2 * t); }

}  // namespace

const char* LandscapeName(Landscape landscape) {
  switch (landscape) {
    case Landscape::kMixed: return "mixed";
    case Landscape::kForest: return "forest";
    case Landscape::kOpenField: return "open-field";
    case Landscape::kSnow: return "snow";
  }
  return "unknown";
}

bool ParseLandscape(const std::string& name, Landscape* landscape) {
  for (Landscape l : kAllLandscapes) {
    if (name == LandscapeName(l)) {
      *landscape = l;
      return true;
    }
  }
  return false;
}

Status WorldOptions::Check() const {
  if (!(size_m > 100) || !(valley_radius_m > 10) || valley_radius_m * 2 > size_m) {
    return Status::InvalidArgument("world: need size_m > 100 and 10 < valley_radius_m < size_m / 2");
  }
  if (rocks < 0 || trees < 0 || rocks > 20000 || trees > 20000) {
    return Status::InvalidArgument("world: rocks and trees must be in [0, 20000]");
  }
  if (route_from_seed && !route.empty()) {
    return Status::InvalidArgument("world: route_from_seed draws the route; give waypoints or it, not both");
  }
  if (!route.empty() && route.size() < 2) return Status::InvalidArgument("world: a route needs >= 2 waypoints");
  for (const Vec3& w : route) {
    if (std::hypot(w.x, w.y) > valley_radius_m) {
      return Status::InvalidArgument("world: route waypoints must stay inside the valley (radius " +
                                     std::to_string(valley_radius_m) + " m)");
    }
    if (!(w.z > 0.5)) return Status::InvalidArgument("world: waypoint altitudes must be > 0.5 m above ground");
  }
  return Status::Ok();
}

Status ReadWorldOptions(const std::string& path, WorldOptions* options) {
  std::ifstream in(path);
  if (!in) return Status::NotFound("cannot open world file " + path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object()) return Status::CorruptData(path + " is not a JSON object");
  try {
    if (j.contains("seed")) options->seed = j["seed"].get<std::uint64_t>();
    if (j.contains("size_m")) options->size_m = j["size_m"].get<double>();
    if (j.contains("valley_radius_m")) options->valley_radius_m = j["valley_radius_m"].get<double>();
    if (j.contains("mountain_height_m")) options->mountain_height_m = j["mountain_height_m"].get<double>();
    if (j.contains("rocks")) options->rocks = j["rocks"].get<int>();
    if (j.contains("trees")) options->trees = j["trees"].get<int>();
    if (j.contains("route_from_seed")) options->route_from_seed = j["route_from_seed"].get<bool>();
    if (j.contains("landscape")) {
      Landscape landscape;
      if (!ParseLandscape(j["landscape"].get<std::string>(), &landscape)) {
        return Status::InvalidArgument(path + ": landscape must be mixed, forest, open-field or snow");
      }
      options->landscape = landscape;
    }
    if (j.contains("route")) {
      options->route.clear();
      for (const auto& w : j["route"])
        options->route.push_back({w.at(0).get<double>(), w.at(1).get<double>(), w.at(2).get<double>()});
    }
  } catch (const nlohmann::json::exception& e) {
    return Status::CorruptData(path + ": " + e.what());
  }
  return options->Check().WithContext(path);
}

double World::Noise(double x, double y, int octave) const {
  const double x0 = std::floor(x), y0 = std::floor(y);
  const double fx = Smooth(x - x0), fy = Smooth(y - y0);
  auto v = [&](double a, double b) {
    return static_cast<double>(Hash(static_cast<std::int64_t>(a), static_cast<std::int64_t>(b),
                                    options_.seed + static_cast<std::uint64_t>(octave)) >>
                               11) /
           9007199254740992.0;
  };
  const double top = v(x0, y0) + fx * (v(x0 + 1, y0) - v(x0, y0));
  const double bottom = v(x0, y0 + 1) + fx * (v(x0 + 1, y0 + 1) - v(x0, y0 + 1));
  return top + fy * (bottom - top);
}

double World::TerrainHeight(double x, double y) const {
  double fbm = 0, amplitude = 1, frequency = 1.0 / 120.0, norm = 0;
  for (int o = 0; o < 5; ++o) {
    fbm += amplitude * Noise(x * frequency, y * frequency, o);
    norm += amplitude;
    amplitude *= 0.5;
    frequency *= 2.1;
  }
  fbm /= norm;
  const double r = std::hypot(x, y);
  const double rise = std::clamp((r - options_.valley_radius_m) / (options_.valley_radius_m * 1.5), 0.0, 1.0);
  // Gentle undulation on the floor, mountains beyond the valley.
  return 0.6 * (fbm - 0.5) + options_.mountain_height_m * rise * rise * (0.4 + fbm);
}

double DistanceToPath(const std::vector<Vec3>& path, double x, double y, std::size_t* nearest) {
  double best = 1e300;
  if (nearest != nullptr) *nearest = 0;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const double dx = path[i + 1].x - path[i].x, dy = path[i + 1].y - path[i].y;
    const double length2 = dx * dx + dy * dy;
    const double t = length2 > 0 ? std::clamp(((x - path[i].x) * dx + (y - path[i].y) * dy) / length2, 0.0, 1.0) : 0.0;
    const double d = std::hypot(x - path[i].x - t * dx, y - path[i].y - t * dy);
    if (d < best) {
      best = d;
      if (nearest != nullptr) *nearest = t < 0.5 ? i : i + 1;
    }
  }
  return best;
}

World::World(const WorldOptions& options) : options_(options) {
  std::mt19937_64 random(options.seed);
  std::vector<Vec3> route = options.route;
  const bool drawn = route.empty() && options.route_from_seed;
  if (drawn) route = DrawRoute(options.seed, options.valley_radius_m);
  if (drawn && route.empty()) {
    status_ = Status::FailedPrecondition("world: seed " + std::to_string(options.seed) +
                                         " could draw no route in a valley of " +
                                         std::to_string(static_cast<int>(options.valley_radius_m)) +
                                         " m radius; a route of 150-600 m needs a wider one");
  }
  if (route.empty()) {
    // A curving climb through the valley: turns both ways, 2 m to 4 m up.
    route = {{0, -45, 2.0}, {5, -25, 2.0}, {-6, -5, 2.5}, {8, 12, 3.0}, {25, 22, 3.5}, {38, 8, 4.0}, {30, -12, 3.5}};
  }
  // Seeds 1, 2, 3, 4 draw forest, open field, snow, mixed, and so on round.
  landscape_ = options.landscape ? *options.landscape : drawn ? kAllLandscapes[options.seed % 4] : Landscape::kMixed;
  int rocks = options.rocks, trees = options.trees;
  if (landscape_ == Landscape::kOpenField) {
    rocks /= 8;
    trees /= 10;
  }
  if (landscape_ == Landscape::kForest) trees *= 3;
  ScatterRocks(rocks, random, route);
  ScatterTrees(trees, landscape_ == Landscape::kForest, random, route);
  if (drawn) AddPassages(random, route);
  for (Vec3 w : route) {
    w.z += TerrainHeight(w.x, w.y);
    route_.push_back(w);
  }
}

// Rocks keep clear of the route so the vehicle never flies into one, but
// may come closer than trees (they are low) and give near texture.
void World::ScatterRocks(int count, std::mt19937_64& random, const std::vector<Vec3>& route) {
  constexpr double kRockClearance = 4;
  std::uniform_real_distribution<double> unit(0, 1);
  const double extent = options_.valley_radius_m * 2.2;
  for (int i = 0; i < count; ++i) {
    const double x = (unit(random) - 0.5) * 2 * extent, y = (unit(random) - 0.5) * 2 * extent;
    if (DistanceToPath(route, x, y) < kRockClearance) continue;
    Box b;
    b.half_size = {0.3 + 1.4 * unit(random), 0.3 + 1.4 * unit(random), 0.2 + 1.2 * unit(random)};
    b.centre = {x, y, TerrainHeight(x, y) + b.half_size.z * 0.6};
    b.yaw_deg = 360 * unit(random);
    b.shade = static_cast<float>(0.6 + 0.4 * unit(random));
    rocks_.push_back(b);
  }
}

// Trees stand round the valley, or in a forest among the route too, with
// their crowns clear of it.
void World::ScatterTrees(int count, bool among_the_route, std::mt19937_64& random, const std::vector<Vec3>& route) {
  const double clearance = among_the_route ? 3.5 : 7;
  std::uniform_real_distribution<double> unit(0, 1);
  for (int i = 0; i < count; ++i) {
    const double angle = unit(random) * 2 * M_PI;
    const double r =
        options_.valley_radius_m * (among_the_route ? 1.8 * std::sqrt(unit(random)) : 0.5 + 1.3 * unit(random));
    Tree t;
    t.base = {r * std::sin(angle), r * std::cos(angle), 0};
    if (DistanceToPath(route, t.base.x, t.base.y) < clearance + t.radius) continue;
    t.base.z = TerrainHeight(t.base.x, t.base.y);
    t.height = 4 + 8 * unit(random);
    t.radius = 1 + 2 * unit(random);
    t.shade = static_cast<float>(0.6 + 0.4 * unit(random));
    // (The first test, at the default radius, keeps the default world's
    // draws as they were; a forest's trees stand closer, so test again.)
    if (among_the_route && DistanceToPath(route, t.base.x, t.base.y) < clearance + t.radius) continue;
    trees_.push_back(t);
  }
}

// Up to three places where the route passes between a close pair of rocks
// or of trees (issue 18): 2 m either side of the vehicle at the closest,
// mid-leg (6 m or more from the turns, which a repeat may cut) and no
// closer than that to any other part of the route.
void World::AddPassages(std::mt19937_64& random, const std::vector<Vec3>& route) {
  constexpr double kGap = 2, kFromTurns = 6;
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<std::size_t> legs;
  for (std::size_t i = 0; i + 1 < route.size(); ++i) {
    if (std::hypot(route[i + 1].x - route[i].x, route[i + 1].y - route[i].y) > 2.5 * kFromTurns) legs.push_back(i);
  }
  std::shuffle(legs.begin(), legs.end(), random);
  int added = 0;
  // Each leg, tried at a few places along it, until three are placed.
  for (std::size_t k = 0; k < 5 * legs.size() && added < 3; ++k) {
    const Vec3 &a = route[legs[k % legs.size()]], &b = route[legs[k % legs.size()] + 1];
    const double length = std::hypot(b.x - a.x, b.y - a.y);
    const double along = kFromTurns + unit(random) * (length - 2 * kFromTurns);
    const double x = a.x + along / length * (b.x - a.x), y = a.y + along / length * (b.y - a.y);
    const double across_x = (b.y - a.y) / length, across_y = -(b.x - a.x) / length;
    const bool trees = unit(random) < 0.5;
    const double half_width = trees ? 1.0 : 0.6 * std::sqrt(2.0);  // a trunk's crown; a rock turned 45 degrees
    bool clear = true;
    for (double side : {-1.0, 1.0}) {
      const double d = kGap + half_width;
      clear = clear && DistanceToPath(route, x + side * d * across_x, y + side * d * across_y) >= d - 1e-6;
    }
    if (!clear) continue;
    for (double side : {-1.0, 1.0}) {
      const double d = kGap + half_width;
      const double px = x + side * d * across_x, py = y + side * d * across_y;
      if (trees) {
        Tree t;
        t.radius = half_width;
        t.height = 5 + 3 * unit(random);
        t.base = {px, py, TerrainHeight(px, py)};
        t.shade = static_cast<float>(0.7 + 0.3 * unit(random));
        trees_.push_back(t);
      } else {
        Box r;
        r.half_size = {0.6, 0.6, 0.9 + 0.5 * unit(random)};
        r.centre = {px, py, 0};
        r.centre.z = TerrainHeight(px, py) + r.half_size.z * 0.8;
        r.yaw_deg = 45 + std::atan2(across_x, across_y) * 180 / M_PI;
        r.shade = static_cast<float>(0.7 + 0.3 * unit(random));
        rocks_.push_back(r);
      }
    }
    ++added;
  }
}

}  // namespace retrace::sim

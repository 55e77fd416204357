#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "retrace/core/status.h"

namespace retrace::sim {

// World frame: x east, y north, z up, metres. Headings are compass degrees
// (0 = north = +y, 90 = east = +x), as the magnetometer reports them.
struct Vec3 {
  double x = 0, y = 0, z = 0;
};

// Horizontal distance from (x, y) to the polyline through `path`; with
// `nearest`, the index of the path point closest along it.
double DistanceToPath(const std::vector<Vec3>& path, double x, double y, std::size_t* nearest = nullptr);

// What covers the valley (issue 18, part 2): how many features a camera
// finds, and how much contrast they have.
enum class Landscape {
  kMixed,      // grass, dirt and rock; rocks and trees (the default world)
  kForest,     // three times the trees, and among them along the route
  kOpenField,  // an eighth of the rocks, a tenth of the trees: few features
  kSnow,       // snow-covered ground: the same objects at low contrast
};
inline constexpr Landscape kAllLandscapes[] = {Landscape::kMixed, Landscape::kForest, Landscape::kOpenField,
                                               Landscape::kSnow};
const char* LandscapeName(Landscape landscape);  // "mixed", "forest", "open-field", "snow"
bool ParseLandscape(const std::string& name, Landscape* landscape);

// A mountain area like the seed paper's Gazebo world (Fig. 18): a valley
// floor for the route, ringed by fractal mountains, with rocks and trees.
// Everything is drawn from `seed`: the same seed gives the same world.
struct WorldOptions {
  std::uint64_t seed = 7;
  double size_m = 600;          // side of the square terrain
  double valley_radius_m = 70;  // flat-ish floor around the origin
  double mountain_height_m = 60;
  int rocks = 400;
  int trees = 260;
  // Waypoints of the default route (x, y, altitude above the valley floor);
  // empty = the built-in loop (about 120 m with turns and a climb), or,
  // with route_from_seed, a route drawn from `seed` (DrawRoute) with
  // passages between close pairs of rocks and trees.
  std::vector<Vec3> route;
  bool route_from_seed = false;
  // Unset: kMixed, or with route_from_seed one drawn from the seed.
  std::optional<Landscape> landscape;
  Status Check() const;
};

// Reads options from a small JSON file ({"seed": 7, "rocks": 200, "route":
// [[x, y, z], ...], "route_from_seed": true, "landscape": "snow"}); missing
// keys keep their defaults.
Status ReadWorldOptions(const std::string& path, WorldOptions* options);

struct Box {  // a rock: an oriented box
  Vec3 centre;
  Vec3 half_size;
  double yaw_deg = 0;
  float shade = 1;
};
struct Tree {  // a trunk and a cone
  Vec3 base;
  double height = 6;
  double radius = 1.5;
  float shade = 1;
};

class World {
 public:
  explicit World(const WorldOptions& options = {});
  const WorldOptions& options() const { return options_; }
  // Not OK when the options asked for something the world could not make
  // (a route drawn from the seed in a valley too small for one); the world
  // is then the default one and must not be flown as if it were asked for.
  const Status& status() const { return status_; }
  // Ground height at (x, y).
  double TerrainHeight(double x, double y) const;
  const std::vector<Box>& rocks() const { return rocks_; }
  const std::vector<Tree>& trees() const { return trees_; }
  // The route's waypoints with z as absolute altitude.
  const std::vector<Vec3>& route() const { return route_; }
  Landscape landscape() const { return landscape_; }

 private:
  double Noise(double x, double y, int octave) const;
  void ScatterRocks(int count, std::mt19937_64& random, const std::vector<Vec3>& route);
  void ScatterTrees(int count, bool among_the_route, std::mt19937_64& random, const std::vector<Vec3>& route);
  void AddPassages(std::mt19937_64& random, const std::vector<Vec3>& route);
  WorldOptions options_;
  Status status_;
  Landscape landscape_ = Landscape::kMixed;
  std::vector<Box> rocks_;
  std::vector<Tree> trees_;
  std::vector<Vec3> route_;
};

}  // namespace retrace::sim

#include "src/sim/world_mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

namespace retrace::sim {
std::vector<std::uint8_t> NoiseTexture(int side, std::uint64_t seed) {
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(side) * side * 4);
  std::mt19937_64 random(seed);
  for (int channel = 0; channel < 4; ++channel) {
    std::vector<double> sum(static_cast<std::size_t>(side) * side, 0.0);
    double amplitude = 1, norm = 0;
    for (int cells = 4; cells <= side / 2; cells *= 2) {
      std::vector<double> lattice(static_cast<std::size_t>(cells) * cells);
      std::uniform_real_distribution<double> unit(0, 1);
      for (double& v : lattice) v = unit(random);
      for (int y = 0; y < side; ++y) {
        for (int x = 0; x < side; ++x) {
          const double fx = static_cast<double>(x) * cells / side, fy = static_cast<double>(y) * cells / side;
          const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
          const double tx = fx - x0, ty = fy - y0;
          const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
          auto at = [&](int i, int j) { return lattice[static_cast<std::size_t>((j % cells) * cells + (i % cells))]; };
          const double top = at(x0, y0) + sx * (at(x0 + 1, y0) - at(x0, y0));
          const double bottom = at(x0, y0 + 1) + sx * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
          sum[static_cast<std::size_t>(y) * side + x] += amplitude * (top + sy * (bottom - top));
        }
      }
      norm += amplitude;
      amplitude *= 0.6;
    }
    // Stretch to the full range so the texture has contrast.
    double low = 1e9, high = -1e9;
    for (double v : sum) {
      low = std::min(low, v);
      high = std::max(high, v);
    }
    for (std::size_t i = 0; i < sum.size(); ++i) {
      pixels[4 * i + static_cast<std::size_t>(channel)] =
          static_cast<std::uint8_t>(std::clamp(255.0 * (sum[i] - low) / (high - low), 0.0, 255.0));
    }
    (void)norm;
  }
  return pixels;
}

namespace {

void AddTriangle(std::vector<Vertex>* v, const Vec3& a, const Vec3& b, const Vec3& c, float kind, float shade) {
  const double ux = b.x - a.x, uy = b.y - a.y, uz = b.z - a.z;
  const double wx = c.x - a.x, wy = c.y - a.y, wz = c.z - a.z;
  double nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
  const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
  if (len > 0) {
    nx /= len;
    ny /= len;
    nz /= len;
  }
  for (const Vec3* p : {&a, &b, &c}) {
    v->push_back({static_cast<float>(p->x), static_cast<float>(p->y), static_cast<float>(p->z), static_cast<float>(nx),
                  static_cast<float>(ny), static_cast<float>(nz), kind, shade});
  }
}

void AddQuad(std::vector<Vertex>* v, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, float kind,
             float shade) {
  AddTriangle(v, a, b, c, kind, shade);
  AddTriangle(v, a, c, d, kind, shade);
}

}  // namespace

void AddBox(std::vector<Vertex>* v, const Box& b, float material) {
  const double c = std::cos(b.yaw_deg * M_PI / 180), s = std::sin(b.yaw_deg * M_PI / 180);
  auto corner = [&](double sx, double sy, double sz) {
    const double lx = sx * b.half_size.x, ly = sy * b.half_size.y;
    return Vec3{b.centre.x + c * lx - s * ly, b.centre.y + s * lx + c * ly, b.centre.z + sz * b.half_size.z};
  };
  const std::array<Vec3, 8> k = {corner(-1, -1, -1), corner(1, -1, -1), corner(1, 1, -1), corner(-1, 1, -1),
                                 corner(-1, -1, 1),  corner(1, -1, 1),  corner(1, 1, 1),  corner(-1, 1, 1)};
  AddQuad(v, k[4], k[5], k[6], k[7], material, b.shade);  // top
  AddQuad(v, k[0], k[1], k[5], k[4], material, b.shade);
  AddQuad(v, k[1], k[2], k[6], k[5], material, b.shade);
  AddQuad(v, k[2], k[3], k[7], k[6], material, b.shade);
  AddQuad(v, k[3], k[0], k[4], k[7], material, b.shade);
}

namespace {

void AddTree(std::vector<Vertex>* v, const Tree& t) {
  constexpr int kSides = 10;
  const double trunk = t.height * 0.3, trunk_radius = t.radius * 0.18;
  for (int k = 0; k < kSides; ++k) {
    const double a0 = 2 * M_PI * k / kSides, a1 = 2 * M_PI * (k + 1) / kSides;
    auto ring = [&](double a, double r, double z) {
      return Vec3{t.base.x + r * std::sin(a), t.base.y + r * std::cos(a), t.base.z + z};
    };
    AddQuad(v, ring(a0, trunk_radius, 0), ring(a1, trunk_radius, 0), ring(a1, trunk_radius, trunk),
            ring(a0, trunk_radius, trunk), kMaterialTrunk, t.shade);
    AddTriangle(v, ring(a0, t.radius, trunk), ring(a1, t.radius, trunk), Vec3{t.base.x, t.base.y, t.base.z + t.height},
                kMaterialCrown, t.shade);
  }
}

// 50 m tiles on the default 600 m world: a frame in the valley sees a
// quarter of them or less, and llvmpipe's cost per draw call stays small
// beside the triangles it saves.
constexpr int kTilesPerSide = 12;

class TileGrid {
 public:
  explicit TileGrid(double size_m) : size_m_(size_m) {}
  int TileOf(double x, double y) const { return Cell(y) * kTilesPerSide + Cell(x); }

 private:
  int Cell(double v) const {
    return std::clamp(static_cast<int>(std::floor((v / size_m_ + 0.5) * kTilesPerSide)), 0, kTilesPerSide - 1);
  }
  double size_m_;
};

// Appends one tile's objects and terrain indices to `g`, with its bounds.
void AppendTile(const std::vector<Vertex>& objects, const std::vector<std::uint32_t>& terrain, Geometry* g) {
  if (objects.empty() && terrain.empty()) return;
  Tile tile;
  tile.first_index = static_cast<std::uint32_t>(g->indices.size());
  for (const Vertex& v : objects) {
    g->indices.push_back(static_cast<std::uint32_t>(g->vertices.size()));
    g->vertices.push_back(v);
  }
  g->indices.insert(g->indices.end(), terrain.begin(), terrain.end());
  tile.index_count = static_cast<std::uint32_t>(g->indices.size()) - tile.first_index;
  const double inf = std::numeric_limits<double>::infinity();
  tile.low = {inf, inf, inf};
  tile.high = {-inf, -inf, -inf};
  for (std::size_t i = tile.first_index; i < g->indices.size(); ++i) {
    const Vertex& v = g->vertices[g->indices[i]];
    tile.low = {std::min<double>(tile.low.x, v.x), std::min<double>(tile.low.y, v.y),
                std::min<double>(tile.low.z, v.z)};
    tile.high = {std::max<double>(tile.high.x, v.x), std::max<double>(tile.high.y, v.y),
                 std::max<double>(tile.high.z, v.z)};
  }
  g->tiles.push_back(tile);
}

}  // namespace

// The terrain is an indexed grid with smooth normals, so llvmpipe shades
// each vertex once; rocks and trees are plain triangles.
Geometry BuildGeometry(const World& world) {
  Geometry g;
  const double size = world.options().size_m;
  constexpr int kGrid = 160;
  const double step = size / kGrid;
  auto height = [&](int i, int j) { return world.TerrainHeight(-size / 2 + i * step, -size / 2 + j * step); };
  for (int j = 0; j <= kGrid; ++j) {
    for (int i = 0; i <= kGrid; ++i) {
      const double dx = height(i + 1, j) - height(i - 1, j), dy = height(i, j + 1) - height(i, j - 1);
      const double nx = -dx / (2 * step), ny = -dy / (2 * step), length = std::sqrt(nx * nx + ny * ny + 1);
      g.vertices.push_back({static_cast<float>(-size / 2 + i * step), static_cast<float>(-size / 2 + j * step),
                            static_cast<float>(height(i, j)), static_cast<float>(nx / length),
                            static_cast<float>(ny / length), static_cast<float>(1 / length), 0, 1});
    }
  }
  const TileGrid grid(size);
  constexpr std::size_t kTiles = kTilesPerSide * kTilesPerSide;
  std::vector<std::vector<std::uint32_t>> terrain(kTiles);
  for (int j = 0; j < kGrid; ++j) {
    for (int i = 0; i < kGrid; ++i) {
      const auto v = static_cast<std::uint32_t>(j * (kGrid + 1) + i);
      const auto up = v + static_cast<std::uint32_t>(kGrid + 1);
      std::vector<std::uint32_t>& tile =
          terrain[static_cast<std::size_t>(grid.TileOf(-size / 2 + (i + 0.5) * step, -size / 2 + (j + 0.5) * step))];
      for (std::uint32_t k : {v, v + 1, up + 1, v, up + 1, up}) tile.push_back(k);
    }
  }
  std::vector<std::vector<Vertex>> objects(kTiles);
  for (const Box& b : world.rocks()) {
    AddBox(&objects[static_cast<std::size_t>(grid.TileOf(b.centre.x, b.centre.y))], b, kMaterialRock);
  }
  for (const Tree& t : world.trees()) AddTree(&objects[static_cast<std::size_t>(grid.TileOf(t.base.x, t.base.y))], t);
  for (std::size_t t = 0; t < kTiles; ++t) AppendTile(objects[t], terrain[t], &g);
  return g;
}

}  // namespace retrace::sim

// The meshes and texture the renderer uploads, built on the CPU from a World.
#pragma once

#include <cstdint>
#include <vector>

#include "retrace/sim/world.h"

namespace retrace::sim {

// Material ids the fragment shader switches on (vertex attribute "kind").
inline constexpr float kMaterialTerrain = 0, kMaterialRock = 1, kMaterialTrunk = 2, kMaterialCrown = 3,
                       kMaterialOccluder = 4;

struct Vertex {
  float x, y, z, nx, ny, nz, kind, shade;
};

// A square of the world and its run of the index buffer, so that the
// renderer can draw only the tiles in view and the nearest first: on
// llvmpipe every submitted triangle costs vertex work, and every fragment
// drawn before a nearer one hides it is shaded for nothing.
struct Tile {
  std::uint32_t first_index = 0, index_count = 0;
  Vec3 low, high;  // the bounding box of its triangles
};

struct Geometry {
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;  // tile after tile
  std::vector<Tile> tiles;             // the non-empty ones
};

// A tiling multi-octave value-noise texture (RGBA, side x side), one
// independent noise per channel, drawn from `seed`.
std::vector<std::uint8_t> NoiseTexture(int side, std::uint64_t seed);

// The terrain as an indexed grid, rocks and trees as plain triangles, cut
// into tiles: each tile's rocks and trees first (they hide the ground
// behind them), then its terrain.
Geometry BuildGeometry(const World& world);

// Five faces of an oriented box (the bottom is never seen), as triangles.
void AddBox(std::vector<Vertex>* vertices, const Box& box, float material);

}  // namespace retrace::sim

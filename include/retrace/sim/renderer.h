#pragma once

#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/sim/world.h"

namespace retrace::sim {

// A forward camera like the AR.Drone 2.0's: 640x360, about 92 degrees
// diagonal field of view, level with the vehicle.
struct CameraOptions {
  int width = 640;
  int height = 360;
  double diagonal_fov_deg = 92;
  // Grey-level noise added to every frame (sigma), seeded per frame.
  double noise_sigma = 1.5;
  Status Check() const;
};

// The sun and the exposure: a repeat under other light than the teach
// (the default is a late-morning sun in the north-east).
struct Lighting {
  double sun_azimuth_deg = 53;    // compass
  double sun_elevation_deg = 59;  // above the horizon
  double brightness = 1;          // scales the lit colour (camera exposure)
  // Distance at which fog hides 63 % of a surface; below the default the
  // air is hazy and the sky greys.
  double visibility_m = 420;
  Status Check() const;
};

// What a frame submits to OpenGL. Both make the same picture: the depth
// test keeps the nearest surface whatever the order.
enum class DrawOrder {
  // The whole world in one call, as built: the reference the other is
  // checked against.
  kEverything,
  // Only the world's tiles that meet the view frustum, nearest first, so
  // that llvmpipe neither transforms what is out of view nor shades ground
  // that a nearer tree hides (bench/sim_render_bench.cc).
  kVisibleNearFirst,
};

struct CameraPose {
  Vec3 position;
  double heading_deg = 0;  // compass
};

// Renders the world with real OpenGL, headless, through EGL: the
// surfaceless Mesa platform (llvmpipe on the CPU) or whatever GPU driver
// EGL finds. Not thread-safe; one per thread.
class Renderer {
 public:
  Renderer();
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  // Creates the EGL context and uploads the world. Fails with a clear
  // message when no EGL display or OpenGL 3.3 context can be made.
  Status Init(const World& world, const CameraOptions& camera = {}, DrawOrder order = DrawOrder::kVisibleNearFirst);
  Status SetLighting(const Lighting& lighting);
  // An 8-bit grey frame (the feature engine's input) and, optionally, the
  // colour frame. `occluders` are boxes that move between frames (walkers,
  // vehicles): drawn this frame only, in a colour nothing taught has.
  Status Render(const CameraPose& pose, cv::Mat* grey, cv::Mat* colour = nullptr,
                const std::vector<Box>& occluders = {});
  // "llvmpipe (LLVM 15...)" or the GPU's name.
  const char* renderer_name() const;
  // Focal length in pixels implied by the field of view.
  double focal_px() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace::sim

// How long the simulator takes to render one camera frame (issue 18 asks
// for a closed loop of at least 50 Hz at 640x360: render, extract, step).
// Each iteration renders the next of 200 poses spaced along the world's
// route, facing along it, at the AR.Drone's camera size; worlds: the demo
// (seed 7, the built-in route) and the drawn routes of seeds 1-3 (seed 1 a
// forest); the counters give the world's trees and rocks, for scale.
// order: 0 the whole world in one call, 1 the visible tiles nearest first
// (retrace::sim::DrawOrder).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/sim/renderer.h"
#include "retrace/sim/world.h"

namespace {

using retrace::sim::CameraPose;
using retrace::sim::Vec3;

// Poses along the route's legs, each looking along its leg.
std::vector<CameraPose> PosesAlong(const std::vector<Vec3>& route, int count) {
  double length = 0;
  for (std::size_t i = 1; i < route.size(); ++i) {
    length += std::hypot(route[i].x - route[i - 1].x, route[i].y - route[i - 1].y);
  }
  std::vector<CameraPose> poses;
  double walked = 0;
  const double spacing = length / count;
  for (std::size_t i = 1; i < route.size() && static_cast<int>(poses.size()) < count; ++i) {
    const Vec3 a = route[i - 1], b = route[i];
    const double leg = std::hypot(b.x - a.x, b.y - a.y);
    if (leg <= 0) continue;
    const double heading = std::atan2(b.x - a.x, b.y - a.y) * 180 / M_PI;
    for (; walked <= leg && static_cast<int>(poses.size()) < count; walked += spacing) {
      const double f = walked / leg;
      poses.push_back({{a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.z + f * (b.z - a.z)}, heading});
    }
    walked -= leg;
  }
  return poses;
}

void BM_RenderAlongTheRoute(benchmark::State& state) {
  retrace::sim::WorldOptions options;
  options.seed = static_cast<std::uint64_t>(state.range(0));
  options.route_from_seed = options.seed != 7;
  const retrace::sim::World world(options);
  retrace::sim::Renderer renderer;
  const auto order = static_cast<retrace::sim::DrawOrder>(state.range(1));
  const retrace::Status status = renderer.Init(world, {}, order);
  if (!world.status().ok() || !status.ok()) {
    state.SkipWithError(world.status().ok() ? status.message().c_str() : world.status().message().c_str());
    return;
  }
  const std::vector<CameraPose> poses = PosesAlong(world.route(), 200);
  cv::Mat grey;
  std::size_t i = 0;
  for (auto _ : state) {
    if (!renderer.Render(poses[i++ % poses.size()], &grey).ok()) {
      state.SkipWithError("render failed");
      return;
    }
    benchmark::DoNotOptimize(grey.data);
  }
  state.counters["trees"] = static_cast<double>(world.trees().size());
  state.counters["rocks"] = static_cast<double>(world.rocks().size());
}
BENCHMARK(BM_RenderAlongTheRoute)
    ->ArgNames({"seed", "order"})
    ->ArgsProduct({{7, 1, 2, 3},
                   {static_cast<int>(retrace::sim::DrawOrder::kEverything),
                    static_cast<int>(retrace::sim::DrawOrder::kVisibleNearFirst)}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3);

}  // namespace

BENCHMARK_MAIN();

// Google Benchmark targets for the lateral offset from the epipole
// (control/lateral_offset.h, LateralCue::kEpipole) on synthetic matches:
// a level camera 2 m behind and 0.5 m beside its keyframe, near and far
// points, and a share of the matches replaced by wrong ones. The share of
// right matches sets how many RANSAC draws the five-point solver needs, so
// it is what the cost of a frame depends on (docs/simulator.md, "A bounded
// RANSAC").
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "retrace/control/lateral_offset.h"

namespace {

constexpr double kFocal = 400, kCx = 319.5, kCy = 179.5;

struct Matches {
  retrace::FeatureSet keyframe, current;
  std::vector<retrace::FilteredMatch> matches;
};

// `count` matches, of which `right_percent` are true; the rest pair a
// keyframe point with a random pixel.
Matches Make(int count, int right_percent) {
  Matches m;
  m.keyframe.image_width = m.current.image_width = 640;
  m.keyframe.image_height = m.current.image_height = 360;
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> across(-10, 10), depth(3, 40), up(-1.5, 6), u(0, 639), v(0, 359);
  std::uniform_int_distribution<int> percent(0, 99);
  const double right = 0.5, behind = 2.0;
  while (static_cast<int>(m.matches.size()) < count) {
    const double x = across(random), y = up(random), z = depth(random);
    retrace::Keypoint k, c;
    k.x = static_cast<float>(kCx + kFocal * x / z);
    k.y = static_cast<float>(kCy + kFocal * (2.0 - y) / z);
    c.x = static_cast<float>(kCx + kFocal * (x - right) / (z + behind));
    c.y = static_cast<float>(kCy + kFocal * (2.0 - y) / (z + behind));
    if (k.x < 0 || k.x >= 640 || k.y < 0 || k.y >= 360 || c.x < 0 || c.x >= 640 || c.y < 0 || c.y >= 360) continue;
    if (percent(random) >= right_percent) {
      c.x = static_cast<float>(u(random));
      c.y = static_cast<float>(v(random));
    }
    m.matches.push_back(
        {static_cast<int>(m.current.keypoints.size()), static_cast<int>(m.keyframe.keypoints.size()), 0});
    m.keyframe.keypoints.push_back(k);
    m.current.keypoints.push_back(c);
  }
  return m;
}

// Arguments: matches, share of right ones (percent), RANSAC's most draws
// (LateralOffsetOptions::epipole_max_draws).
void BM_EstimateOffsetByEpipole(benchmark::State& state) {
  const Matches m = Make(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  retrace::LateralOffsetOptions options;
  options.epipole_max_draws = static_cast<int>(state.range(2));
  retrace::LateralOffsetEstimate estimate;
  for (auto _ : state) {
    estimate = retrace::EstimateOffsetByEpipole(m.current, m.keyframe, m.matches, kFocal, options);
    benchmark::DoNotOptimize(estimate);
  }
  state.counters["valid"] = estimate.valid ? 1 : 0;
  state.counters["inliers"] = estimate.points;
  state.counters["ratio"] = estimate.offset_ratio;  // the truth: 0.5 / 2 = 0.25
}
BENCHMARK(BM_EstimateOffsetByEpipole)
    ->ArgsProduct({{150}, {90, 60, 40, 25}, {50, 100, 1000}})
    ->Args({400, 40, 100})
    ->Args({400, 40, 1000})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

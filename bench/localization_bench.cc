// Google Benchmark targets for the localization kernels on a synthetic
// forward-moving route with ground truth (src/testing/synthetic_route.h):
// a window of segments, a global query with and without the keyframe index,
// and one sequential-filter update. Real-image figures come from
// `retrace bench localize`.
#include <benchmark/benchmark.h>

#include <random>

#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/segment_localizer.h"
#include "retrace/localization/sequential_localizer.h"
#include "src/testing/synthetic_route.h"

namespace {

using retrace::testing::CameraPose;

// 100 keyframes 2 m apart along a long corridor (the unit tests' scene,
// stretched), ~1000 features each; the query is inside segment 50.
struct Route {
  retrace::testing::SyntheticScene scene = retrace::testing::MakeCorridorScene(12000, 12, 5, 4, 300, 3);
  retrace::KeyframeSet keyframes;
  retrace::KeyframeIndex index;
  retrace::FeatureSet query;
  Route() {
    std::mt19937_64 random(5);
    retrace::testing::ViewNoise noise;
    for (int k = 0; k < 100; ++k) {
      auto view = retrace::testing::RenderView(scene, CameraPose{0, 0, 2.0 * k, 0}, noise, random);
      keyframes.Add(view.features);
    }
    index.Build(keyframes);
    query = retrace::testing::RenderView(scene, CameraPose{0.1, 0.05, 101.0, 0.01}, noise, random).features;
  }
};

const Route& TheRoute() {
  static const Route route;
  return route;
}

void BM_LocalizeWindow(benchmark::State& state) {
  const Route& route = TheRoute();
  retrace::SegmentLocalizer localizer(&route.keyframes);
  for (auto _ : state) {
    auto result = localizer.LocalizeWindow(route.query, 50, static_cast<int>(state.range(0)));
    if (result.best_segment != 50) state.SkipWithError("window localized the wrong segment");
    benchmark::DoNotOptimize(result);
  }
  state.counters["query_features"] = static_cast<double>(route.query.size());
}
BENCHMARK(BM_LocalizeWindow)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_LocalizeGlobal(benchmark::State& state) {
  const Route& route = TheRoute();
  retrace::LocalizerOptions options;
  options.method = retrace::LocalizationMethod::kInlierCount;
  retrace::SegmentLocalizer localizer(&route.keyframes, options);
  const bool indexed = state.range(0) != 0;
  if (indexed) localizer.SetIndex(&route.index);
  for (auto _ : state) {
    auto result = localizer.LocalizeGlobal(route.query);
    if (std::abs(result.best_segment - 50) > 1) state.SkipWithError("global localization missed");
    benchmark::DoNotOptimize(result);
  }
  state.SetLabel(indexed ? "keyframe index" : "every segment");
}
BENCHMARK(BM_LocalizeGlobal)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_SequentialUpdate(benchmark::State& state) {
  const int segments = static_cast<int>(state.range(0));
  retrace::SequentialLocalizer hmm;
  hmm.Reset(segments);
  std::vector<int> candidates(segments);
  std::vector<double> scores(segments);
  for (int s = 0; s < segments; ++s) {
    candidates[s] = s;
    scores[s] = s == segments / 2 ? 50 : 5;
  }
  for (auto _ : state) benchmark::DoNotOptimize(hmm.Update(candidates, scores));
}
BENCHMARK(BM_SequentialUpdate)->Arg(100)->Arg(1000)->Arg(10000);

}  // namespace

BENCHMARK_MAIN();

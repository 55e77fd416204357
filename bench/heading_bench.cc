// Google Benchmark targets for the whole-image heading cue in flight
// (heading/heading_cue.h): making a live frame's cue (once per frame), and
// comparing it with a keyframe's stored cue (decode + correlation: what a
// repeat pays per keyframe it checks; issue 17 asks <= 2 ms). The images
// are opencv-doc's graf1 / graf3 / home scaled to each size: the cost
// depends on the content too (a real image's flat patches and edges made
// the frame's cue 1.6x slower than blurred noise), so blurred noise is
// only the fallback where opencv-doc is not installed.
#include <benchmark/benchmark.h>

#include <vector>

#include <opencv2/imgproc.hpp>

#include "retrace/heading/heading_cue.h"
#include "src/testing/test_data.h"

namespace {

cv::Mat Image(int width, int height, int seed) {
  static const char* const kSamples[] = {"graf1.png", "graf3.png", "home.jpg"};
  cv::Mat sample = retrace::testing::LoadOpenCvSample(kSamples[seed % 3]);
  if (sample.empty()) return retrace::testing::BlurredNoise(width, height, seed, 4.0);
  cv::resize(sample, sample, {width, height}, 0, 0, cv::INTER_AREA);
  return sample;
}

// As a repeat makes it: its working buffers kept from frame to frame.
void BM_MakeFrameCue(benchmark::State& state) {
  const cv::Mat image = Image(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
  const retrace::ImageShiftOptions options;
  retrace::ImageCue cue;
  retrace::ImageCueScratch scratch;
  for (auto _ : state) {
    if (!retrace::MakeImageCue(image, options, &cue, &scratch).ok()) state.SkipWithError("MakeImageCue failed");
    benchmark::DoNotOptimize(cue);
  }
}
BENCHMARK(BM_MakeFrameCue)->Args({640, 360})->Args({640, 480})->Args({1024, 384})->Unit(benchmark::kMillisecond);

// One cue with buffers of its own (teach, eval): what the buffers save.
void BM_MakeOneCue(benchmark::State& state) {
  const cv::Mat image = Image(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
  const retrace::ImageShiftOptions options;
  retrace::ImageCue cue;
  for (auto _ : state) {
    if (!retrace::MakeImageCue(image, options, &cue).ok()) state.SkipWithError("MakeImageCue failed");
    benchmark::DoNotOptimize(cue);
  }
}
BENCHMARK(BM_MakeOneCue)->Args({640, 360})->Args({640, 480})->Args({1024, 384})->Unit(benchmark::kMillisecond);

void BM_CompareStoredCue(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0)), height = static_cast<int>(state.range(1));
  const retrace::ImageShiftOptions options;
  retrace::ImageCue keyframe, frame, decoded;
  std::vector<std::uint8_t> stored;
  if (!retrace::MakeImageCue(Image(width, height, 2), options, &keyframe).ok() ||
      !retrace::MakeImageCue(Image(width, height, 3), options, &frame).ok() ||
      !retrace::EncodeImageCue(keyframe, options, &stored).ok()) {
    state.SkipWithError("cannot make the cues");
    return;
  }
  retrace::ShiftCurve curve;
  for (auto _ : state) {
    if (!retrace::DecodeImageCue(stored, options, &decoded).ok() ||
        !retrace::CompareImageCues(decoded, frame, options, &curve).ok()) {
      state.SkipWithError("compare failed");
    }
    benchmark::DoNotOptimize(curve);
  }
  state.counters["stored_bytes"] = static_cast<double>(stored.size());
}
BENCHMARK(BM_CompareStoredCue)->Args({640, 360})->Args({640, 480})->Args({1024, 384})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

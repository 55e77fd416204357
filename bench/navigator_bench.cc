// How long a service call waits behind frame processing (issue 20 asks at
// most 100 ms): a camera thread streams frames through one Navigator as
// fast as it takes them, and the benchmark calls a service (repeat_route(),
// which takes the lock every service takes) at random moments between
// them. Each iteration's time is that one call's wait; the counters give
// its median, 99th percentile and maximum in ms. The route is a zoom
// flight into opencv-doc's graf1 taught at the camera's size (scaled to at
// most 4095 px, as the navigator stores it), so repeat frames are extracted
// at that size.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "retrace/navigator/navigator.h"
#include "retrace/navigator/navigator_options.h"
#include "src/testing/synthetic_flight.h"
#include "src/testing/test_data.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kFrames = 8;
constexpr double kHeading = 90, kAltitude = 2;

retrace::NavigatorOptions Options() {
  retrace::NavigatorOptions options;
  options.repeat.index.vocabulary_size = 512;  // a short route: a small index trains quickly
  options.repeat.index.training_descriptors = 5000;
  return options;
}

// Streams the frames through the navigator, over and over, until stopped.
class Camera {
 public:
  Camera(retrace::Navigator* navigator, const std::vector<cv::Mat>* frames, double t0)
      : thread_([this, navigator, frames, t0] {
          for (int i = 0; !stop_; ++i) {
            const double t = t0 + 0.05 * i;
            navigator->OnTelemetry({t, kHeading, kAltitude});
            const retrace::FrameResult result = navigator->OnFrame((*frames)[static_cast<std::size_t>(i % kFrames)], t);
            // At the route's end the engine looks at no frame: start it over.
            if (result.state == retrace::RepeatState::kFinished) navigator->Relocalize();
          }
        }) {}
  ~Camera() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

void Report(benchmark::State& state, std::vector<double> waits_ms) {
  if (waits_ms.empty()) return;
  std::sort(waits_ms.begin(), waits_ms.end());
  auto at = [&](double q) { return waits_ms[static_cast<std::size_t>(q * static_cast<double>(waits_ms.size() - 1))]; };
  state.counters["p50_ms"] = at(0.5);
  state.counters["p99_ms"] = at(0.99);
  state.counters["max_ms"] = waits_ms.back();
}

// Times service calls at random moments while `camera` runs.
void MeasureWaits(benchmark::State& state, retrace::Navigator* navigator) {
  std::mt19937 random(7);
  std::uniform_int_distribution<int> pause_us(0, 30000);
  std::vector<double> waits;
  for (auto _ : state) {
    std::this_thread::sleep_for(std::chrono::microseconds(pause_us(random)));
    const auto start = Clock::now();
    benchmark::DoNotOptimize(navigator->repeat_route());
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    state.SetIterationTime(seconds);
    waits.push_back(seconds * 1000);
  }
  Report(state, std::move(waits));
}

bool Frames(cv::Size size, std::vector<cv::Mat>* frames, benchmark::State& state, const char* sample = "graf1.png") {
  const cv::Mat scene = retrace::testing::LoadOpenCvSample(sample);
  if (scene.empty()) {
    state.SkipWithError(retrace::testing::MissingSampleMessage(sample).c_str());
    return false;
  }
  for (int i = 0; i < kFrames; ++i) frames->push_back(retrace::testing::FlightFrame(scene, i * 3, size, 0.02));
  return true;
}

std::string RoutePath(const char* what) {
  return (fs::temp_directory_path() / ("retrace_navigator_bench_" + std::to_string(getpid()) + what)).string();
}

void BM_ServiceWaitWhileTeaching(benchmark::State& state) {
  std::vector<cv::Mat> frames;
  if (!Frames({static_cast<int>(state.range(0)), static_cast<int>(state.range(1))}, &frames, state)) return;
  const std::string route = RoutePath(".teach.route");
  retrace::Navigator navigator(Options());
  if (!navigator.StartTeach(route, true).ok()) {
    state.SkipWithError("cannot start teaching");
    return;
  }
  {
    Camera camera(&navigator, &frames, 0);
    MeasureWaits(state, &navigator);
  }
  navigator.StopTeach();
  fs::remove(route);
}

// Repeats the graf1 route with frames of `scene`: graf1 itself (tracking),
// or another scene (lost: the heading cue is read every frame).
void MeasureRepeat(benchmark::State& state, const char* scene) {
  const cv::Size size(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::vector<cv::Mat> taught, flown;
  if (!Frames(size, &taught, state) || !Frames(size, &flown, state, scene)) return;
  const std::string route = RoutePath(".repeat.route");
  retrace::Navigator navigator(Options());
  bool ok = navigator.StartTeach(route, true).ok();
  for (int i = 0; ok && i < kFrames; ++i) {
    navigator.OnTelemetry({0.1 * i, kHeading, kAltitude});
    ok = navigator.OnFrame(taught[static_cast<std::size_t>(i)], 0.1 * i).status.ok();
  }
  if (!ok || !navigator.StopTeach().ok() || !navigator.StartRepeat(route).ok()) {
    state.SkipWithError("cannot teach the route to repeat");
    fs::remove(route);
    return;
  }
  {
    Camera camera(&navigator, &flown, 100);
    MeasureWaits(state, &navigator);
  }
  ok = navigator.StopRepeat().ok();
  fs::remove(route);
}

void BM_ServiceWaitWhileRepeating(benchmark::State& state) { MeasureRepeat(state, "graf1.png"); }
void BM_ServiceWaitWhileLost(benchmark::State& state) { MeasureRepeat(state, "home.jpg"); }

// 640x480 (the paper's camera class), 1920x1080, 2592x1944 (5 MP), and a
// 6000x1500 panorama the navigator scales to 4095x1024.
void CameraSizes(benchmark::internal::Benchmark* b) {
  for (auto [width, height] : {std::pair{640, 480}, {1920, 1080}, {2592, 1944}, {6000, 1500}}) b->Args({width, height});
  b->Iterations(150)->UseManualTime()->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_ServiceWaitWhileTeaching)->Apply(CameraSizes);
BENCHMARK(BM_ServiceWaitWhileRepeating)->Apply(CameraSizes);
BENCHMARK(BM_ServiceWaitWhileLost)->Apply(CameraSizes);

}  // namespace

BENCHMARK_MAIN();

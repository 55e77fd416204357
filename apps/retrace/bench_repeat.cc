// `retrace bench repeat`: one repeat step and global localization on routes
// of 100, 1000 and 10000 keyframes, the route size on disk, and the peak
// memory of a real `retrace repeat` over 1000 keyframes, beside an
// OpenCV-only pipeline (ORB, BFMatcher, findHomography) doing the same
// work on the same frames.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include <filesystem>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/retrace/bench_command.h"
#include "apps/retrace/bench_support.h"
#include "apps/retrace/cli_support.h"
#include "retrace/navigator/navigator.h"
#include "retrace/repeat/repeat_engine.h"
#include "retrace/route/teach_recorder.h"

namespace retrace::cli {
namespace {

namespace fs = std::filesystem;

struct RepeatBenchArgs {
  std::string refs;
  std::string queries;
  int frames = 40;
  int width = 640, height = 480;
  std::string trace;  // a CSV line per repeat frame
  bool skip_10000 = false;
  bool json = false;
};

// Runs `command` in a fresh process and returns the peak resident memory
// it reports, so the figure is what that process needs, not this
// benchmark's (a forked copy would inherit our own footprint).
double ChildPeakRssMb(const std::string& command) {
  FILE* pipe = popen((command + " 2>/dev/null").c_str(), "r");
  if (pipe == nullptr) return -1;
  std::string output;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) output += buffer;
  if (pclose(pipe) != 0) return -1;
  const nlohmann::json result = nlohmann::json::parse(output, nullptr, false);
  return result.is_object() && result.contains("peak_rss_mb") ? result["peak_rss_mb"].get<double>() : -1;
}

// The bench's one walk clock: taught keyframe i and query i are stamped
// i steps apart at this pace, in the teach, the tiled routes and the repeat.
constexpr double kSecondsPerWalkStep = 0.1;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

// `count` keyframes tiled from `records`, written as a route file (no
// stored index: what a route taught before indexes were stored looks like).
Status WriteTiledRoute(const std::string& path, const RouteInfo& info, const std::vector<KeyframeRecord>& records,
                       int count) {
  RouteWriter writer;
  Status status = writer.Create(path, info);
  for (int k = 0; status.ok() && k < count; ++k) {
    KeyframeRecord r = records[k % records.size()];
    r.timestamp = kSecondsPerWalkStep * k;
    status = writer.Append(r);
  }
  return status.ok() ? writer.Close() : status;
}

// Route open to the first localized frame, as a vehicle starts a repeat
// from an unknown place: the navigator loads the route (its stored index
// included) and localizes frames over the whole route until one is placed
// in a segment (at most 10 frames).
struct StartTiming {
  Status status;
  double first_frame_ms = 0;  // route open to the first frame's result
  double localized_ms = -1;   // route open to the first localized frame; -1 = none in 10
  int frames = 0;             // frames it took
};
StartTiming TimeStart(const std::string& route, const std::vector<cv::Mat>& frames) {
  StartTiming timing;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  };
  Navigator navigator;
  timing.status = navigator.StartRepeat(route);
  for (int i = 0; timing.status.ok() && i < std::min<int>(10, static_cast<int>(frames.size())); ++i) {
    navigator.OnTelemetry({0.05 * i, 90, 1.5});
    const FrameResult result = navigator.OnFrame(frames[i], 0.05 * i);
    timing.status = result.status;
    if (i == 0) timing.first_frame_ms = elapsed();
    if (result.segment >= 0) {
      timing.localized_ms = elapsed();
      timing.frames = i + 1;
      break;
    }
  }
  return timing;
}

// The first start of a route without a stored index (it is built and
// stored then), and the median and range of three starts after it.
Status MeasureStart(const std::string& route, const std::vector<cv::Mat>& frames, int size, nlohmann::json* out) {
  const StartTiming first = TimeStart(route, frames);
  if (!first.status.ok()) return first.status;
  std::vector<double> ms, localized_ms;
  int frames_needed = 0;
  for (int run = 0; run < 3; ++run) {
    const StartTiming t = TimeStart(route, frames);
    if (!t.status.ok()) return t.status;
    ms.push_back(t.first_frame_ms);
    localized_ms.push_back(t.localized_ms);
    frames_needed = t.frames;
  }
  const auto [low, high] = std::minmax_element(ms.begin(), ms.end());
  (*out)[fmt::format("start_ms_{}", size)] = Median(ms);
  (*out)[fmt::format("start_ms_{}_range", size)] = {*low, *high};
  (*out)[fmt::format("start_localized_ms_{}", size)] = Median(localized_ms);
  (*out)[fmt::format("start_localized_frames_{}", size)] = frames_needed;
  (*out)[fmt::format("first_start_ms_{}", size)] = first.first_frame_ms;
  std::cerr << fmt::format(
      "start over {} keyframes: first frame's global localization {:.1f} ms after route open "
      "(range {:.1f}-{:.1f}), localized after {} frame(s) in {:.1f} ms; the first start (which "
      "builds and stores the index where the route has none): {:.0f} ms\n",
      size, Median(ms), *low, *high, frames_needed, Median(localized_ms), first.first_frame_ms);
  return Status::Ok();
}

int RunRepeatBench(RepeatBenchArgs args) {
  const std::string shared = SharedDataDir();
  std::string source = fmt::format("gardens-point day_right route, day_left frames, {}x{}", args.width, args.height);
  if (args.refs.empty()) args.refs = shared + "/gardens-point/day_right";
  if (args.queries.empty()) args.queries = shared + "/gardens-point/day_left";
  if (!fs::is_directory(args.refs) || !fs::is_directory(args.queries)) {
    std::cerr << "note: " << args.refs << " not found; using /usr/share/doc/opencv-doc/examples/data "
              << "instead, so the figures are about speed and size only\n";
    args.refs = args.queries = "/usr/share/doc/opencv-doc/examples/data";
    source = fmt::format("opencv-doc sample images (fallback), {}x{}", args.width, args.height);
  }
  std::vector<cv::Mat> route_frames, query_frames;
  const cv::Size frame_size(args.width, args.height);
  Status status = LoadFramesResized(args.refs, 2, 0, 100, frame_size, &route_frames);
  if (status.ok()) status = LoadFramesResized(args.queries, 2, 1, args.frames, frame_size, &query_frames);
  if (!status.ok()) return Fail(status);

  const fs::path work = fs::temp_directory_path() / ("retrace-bench-repeat-" + std::to_string(getpid()));
  fs::create_directories(work);
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(dir, e);
    }
  } cleanup{work};

  // Teach the 100-keyframe route through the real recorder (no thumbnails:
  // the size target counts features only).
  const std::string route100 = (work / "route100.db").string();
  TeachOptions teach_options;
  teach_options.min_match_fraction = 0;
  teach_options.every_n_frames = 1;
  teach_options.thumbnails = false;
  TeachRecorder teach;
  status = teach.Start(route100, teach_options);
  if (!status.ok()) return Fail(status);
  {
    ProgressBar progress("teach 100", 100);
    for (int i = 0; i < 100; ++i) {
      const TeachStep step = teach.Offer(route_frames[i], {kSecondsPerWalkStep * i, 90, 1.5});
      if (!step.status.ok()) return Fail(step.status);
      progress.Advance();
    }
  }
  status = teach.Finish();
  if (!status.ok()) return Fail(status);
  const double bytes_per_keyframe = static_cast<double>(fs::file_size(route100)) / teach.keyframes();

  // Tile it to 1000 keyframes on disk for the memory figure.
  RouteReader reader;
  status = reader.Open(route100);
  if (!status.ok()) return Fail(status);
  std::vector<KeyframeRecord> records(reader.keyframes());
  for (int k = 0; k < reader.keyframes(); ++k) {
    status = reader.Read(k, &records[k]);
    if (!status.ok()) return Fail(status);
  }
  const std::string route1000 = (work / "route1000.db").string();
  status = WriteTiledRoute(route1000, reader.info(), records, 1000);
  if (!status.ok()) return Fail(status);

  // Start-up: the taught 100-keyframe route (its index stored at teach) and
  // a 10 000-keyframe one (stored at its first start).
  nlohmann::json out;
  {
    KeyframeIndexData stored;
    if (!reader.ReadIndex(&stored).ok()) std::cerr << "note: the taught route stores no index\n";
  }
  status = MeasureStart(route100, query_frames, 100, &out);
  if (status.ok() && !args.skip_10000) {
    const std::string route10000 = (work / "route10000.db").string();
    status = WriteTiledRoute(route10000, reader.info(), records, 10000);
    if (status.ok()) status = MeasureStart(route10000, query_frames, 10000, &out);
    fs::remove(route10000);
  }
  if (!status.ok()) return Fail(status);

  // One repeat step: detect, describe, match the window, filter, localize, control.
  // Through the navigator, as in flight (frame normalization and the
  // velocity loop included).
  Navigator navigator;
  status = navigator.StartRepeat(route100, 0);
  if (!status.ok()) return Fail(status);
  std::vector<double> step_ms, tracking_ms, cue_ms;
  int tracked = 0, tracked_on_truth = 0;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> trace(nullptr, std::fclose);
  if (!args.trace.empty()) {
    trace.reset(std::fopen(args.trace.c_str(), "w"));
    if (!trace) return Fail(Status::IoError("cannot write " + args.trace));
    std::fprintf(trace.get(),
                 "frame,truth_segment,state,segment,start_matches,end_matches,steering_matches,size_ratio,"
                 "heading_source\n");
  }
  // The same clock as the teach: query i is day_left frame 2i + 1, taught
  // keyframe i day_right frame 2i, and both walks kept one pace.
  for (int i = 0; i < args.frames; ++i) {
    navigator.OnTelemetry({kSecondsPerWalkStep * i, 90, 1.5});
    const FrameResult step = navigator.OnFrame(query_frames[i], kSecondsPerWalkStep * i);
    if (!step.status.ok()) return Fail(step.status);
    step_ms.push_back(step.milliseconds);
    tracked += step.state == RepeatState::kTracking ? 1 : 0;
    // Query i (day_left frame 2i + 1) lies between route keyframes i and
    // i + 1 (day_right frames 2i and 2i + 2): segment i. Within one of it
    // counts, as the issue asks.
    const bool on_truth = step.state == RepeatState::kTracking && std::abs(step.segment - i) <= 1;
    tracked_on_truth += on_truth ? 1 : 0;
    if (trace) {
      std::fprintf(trace.get(), "%d,%d,%s,%d,%d,%d,%zu,%.4f,%s\n", i, i, RepeatStateName(step.state), step.segment,
                   step.start_matches, step.end_matches, step.matched_points.size(), step.size_ratio,
                   step.heading_source);
    }
    if (step.state == RepeatState::kTracking) tracking_ms.push_back(step.milliseconds);
    if (step.heading_cue_keyframe >= 0) cue_ms.push_back(step.heading_cue_milliseconds);
  }

  // The OpenCV-only peer on the same frames: ORB, BFMatcher with crossCheck
  // against the same four keyframes a window uses, findHomography (RANSAC).
  auto orb = cv::ORB::create(1000);
  std::vector<std::vector<cv::KeyPoint>> kf_points(4);
  std::vector<cv::Mat> kf_descriptors(4);
  for (int k = 0; k < 4; ++k) orb->detectAndCompute(route_frames[k], cv::noArray(), kf_points[k], kf_descriptors[k]);
  cv::BFMatcher matcher(cv::NORM_HAMMING, true);
  std::vector<double> opencv_ms;
  for (int i = 0; i < args.frames; ++i) {
    opencv_ms.push_back(MedianMs(1, [&] {
      std::vector<cv::KeyPoint> points;
      cv::Mat descriptors;
      orb->detectAndCompute(query_frames[i], cv::noArray(), points, descriptors);
      for (int k = 0; k < 4; ++k) {
        std::vector<cv::DMatch> matches;
        matcher.match(descriptors, kf_descriptors[k], matches);
        std::vector<cv::Point2f> a, b;
        for (const cv::DMatch& m : matches) {
          a.push_back(points[m.queryIdx].pt);
          b.push_back(kf_points[k][m.trainIdx].pt);
        }
        if (a.size() >= 8) cv::findHomography(b, a, cv::RANSAC, 3.0);
      }
    }));
  }

  // Global localization as the route grows (tiled, keyframe index).
  FeatureExtractor extractor;
  std::vector<FeatureSet> query_features(std::min(args.frames, 10));
  for (std::size_t q = 0; q < query_features.size(); ++q) extractor.Extract(query_frames[q], &query_features[q]);
  for (int size : {100, 1000, 10000}) {
    if (size == 10000 && args.skip_10000) continue;
    KeyframeSet keyframes;
    for (int k = 0; k < size; ++k) keyframes.Add(records[k % records.size()].features);
    KeyframeIndex index;
    const auto build_start = std::chrono::steady_clock::now();
    status = index.Build(keyframes);
    if (!status.ok()) return Fail(status);
    const double build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - build_start).count();
    LocalizerOptions options;
    options.method = LocalizationMethod::kInlierCount;
    SegmentLocalizer localizer(&keyframes, options);
    localizer.SetIndex(&index);
    std::vector<double> times;
    for (const FeatureSet& f : query_features) times.push_back(MedianMs(3, [&] { localizer.LocalizeGlobal(f); }));
    out[fmt::format("global_ms_{}", size)] = Median(times);
    out[fmt::format("index_build_ms_{}", size)] = build_ms;
    std::cerr << fmt::format("global localization over {} keyframes: {:.2f} ms (index built in {:.0f} ms)\n", size,
                             Median(times), build_ms);
  }

  // Peak memory of a real repeat over the 1000-keyframe route: the library
  // alone (retrace-repeat-memory, what an on-board process needs) and the
  // CLI's `retrace repeat` (which also carries OpenCV's codecs).
  const fs::path frames_dir = work / "frames";
  fs::create_directories(frames_dir);
  for (int i = 0; i < args.frames; ++i) {
    cv::imwrite((frames_dir / fmt::format("frame{:04d}.jpg", i)).string(), query_frames[i],
                {cv::IMWRITE_JPEG_QUALITY, 95});
  }
  const fs::path self = fs::read_symlink("/proc/self/exe");
  const fs::path probe = self.parent_path() / "retrace-repeat-memory";
  double rss = -1;
  if (fs::exists(probe)) {
    rss = ChildPeakRssMb(Quoted(probe) + " " + Quoted(route1000) + " " + Quoted(frames_dir) + " 0");
  } else {
    std::cerr << "note: " << probe << " not found (it is built and installed beside retrace); "
              << "no library memory figure\n";
  }
  const double rss_cli =
      ChildPeakRssMb(Quoted(self) + " repeat --route " + Quoted(route1000) + " --images " + Quoted(frames_dir) +
                     " --out " + Quoted(work / "repeat-out") + " --start-segment 0 --json");

  out["source"] = source;
  out["step_ms"] = Median(step_ms);
  out["step_ms_tracking"] = Median(tracking_ms);
  // The whole-image heading cue's share: how often a step read it and what
  // those readings cost (the frame's cue, the stored one's decoding, the
  // comparison).
  out["heading_cue_fraction"] = static_cast<double>(cue_ms.size()) / args.frames;
  out["heading_cue_ms"] = cue_ms.empty() ? 0.0 : Median(cue_ms);
  out["opencv_pipeline_ms"] = Median(opencv_ms);
  out["tracked_fraction"] = static_cast<double>(tracked) / args.frames;
  out["tracked_on_truth_fraction"] = static_cast<double>(tracked_on_truth) / args.frames;
  out["rss_mb_1000"] = rss;
  out["rss_mb_1000_cli"] = rss_cli;
  out["bytes_per_keyframe"] = bytes_per_keyframe;
  out["keyframe_features_median"] = [&] {
    std::vector<double> n;
    for (const KeyframeRecord& r : records) n.push_back(static_cast<double>(r.features.size()));
    return Median(n);
  }();
  if (args.json) {
    std::cout << out.dump() << "\n";
    return kExitOk;
  }
  std::cout << fmt::format(
      "{}\n  repeat step (detect, describe, window match, filter, localize, control): {:.2f} ms median "
      "(tracking {:.0f} % of frames, {:.0f} % within one segment of the truth; the heading cue read in {:.0f} %, "
      "{:.2f} ms median)\n"
      "  OpenCV ORB + BFMatcher + findHomography, same frames and window: {:.2f} ms\n"
      "  global localization: 100 kf {:.2f} ms, 1000 kf {:.2f} ms, 10000 kf {}\n"
      "  route open to first localized frame: 100 kf {:.1f} ms, 10000 kf {}\n"
      "  peak memory repeating 1000 keyframes: {:.1f} MB (the library alone), {:.1f} MB (`retrace repeat`)\n"
      "  route size: {:.0f} bytes per keyframe ({:.0f} features median, no thumbnails)\n",
      source, out["step_ms"].get<double>(), 100 * out["tracked_fraction"].get<double>(),
      100 * out["tracked_on_truth_fraction"].get<double>(), 100 * out["heading_cue_fraction"].get<double>(),
      out["heading_cue_ms"].get<double>(), out["opencv_pipeline_ms"].get<double>(), out["global_ms_100"].get<double>(),
      out["global_ms_1000"].get<double>(),
      out.contains("global_ms_10000") ? fmt::format("{:.2f} ms", out["global_ms_10000"].get<double>()) : "skipped",
      out["start_ms_100"].get<double>(),
      out.contains("start_ms_10000") ? fmt::format("{:.1f} ms", out["start_ms_10000"].get<double>()) : "skipped", rss,
      rss_cli, bytes_per_keyframe, out["keyframe_features_median"].get<double>());
  return kExitOk;
}

}  // namespace

void AddBenchRepeatCommand(CLI::App& bench, int* exit_code) {
  auto args = std::make_shared<RepeatBenchArgs>();
  CLI::App* cmd =
      bench.add_subcommand("repeat", "Repeat step, global localization vs route length, memory, route size");
  cmd->add_option("--refs", args->refs, "Route images (default: <shared data>/gardens-point/day_right)");
  cmd->add_option("--queries", args->queries, "Repeat images (default: .../gardens-point/day_left)");
  cmd->add_option("--frames", args->frames, "Repeat frames timed")->check(CLI::Range(4, 1000))->capture_default_str();
  cmd->add_option("--width", args->width, "Frame width the route and the repeat are brought to")
      ->check(CLI::Range(64, 4096))
      ->capture_default_str();
  cmd->add_option("--height", args->height, "Frame height")->check(CLI::Range(48, 4096))->capture_default_str();
  cmd->add_option("--trace", args->trace, "CSV: each repeat frame's state, segment and matches beside the truth");
  cmd->add_flag("--skip-10000", args->skip_10000, "Skip the 10000-keyframe route (needs ~1 GB and ~20 s)");
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunRepeatBench(*args); });
}

}  // namespace retrace::cli

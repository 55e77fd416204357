// `retrace bench localize`: what one repeat step's localization costs on a
// real route: a window of segments (the paper's Section 7) and a global
// query through the keyframe index, with the exhaustive global query and
// the paper's Methods beside them, all on the same frames.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/retrace/bench_command.h"
#include "apps/retrace/bench_support.h"
#include "apps/retrace/cli_support.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/localization/segment_localizer.h"

namespace retrace::cli {
namespace {

struct LocalizeBenchArgs {
  std::string refs;
  std::string queries;
  int keyframes = 100;
  int queries_count = 30;
  int width = 640;
  int height = 480;
  bool json = false;
};

constexpr const char* kFallbackDir = "/usr/share/doc/opencv-doc/examples/data";

int RunLocalizeBench(LocalizeBenchArgs args) {
  const std::string shared = SharedDataDir();
  std::string source = "gardens-point (day_right route, day_left queries)";
  if (args.refs.empty()) args.refs = shared + "/gardens-point/day_right";
  if (args.queries.empty()) args.queries = shared + "/gardens-point/day_left";
  std::error_code error;
  if (!std::filesystem::is_directory(args.refs, error) || !std::filesystem::is_directory(args.queries, error)) {
    std::cerr << "note: " << args.refs << " or " << args.queries << " not found; benchmarking on " << kFallbackDir
              << " (opencv-doc) instead, so the figures are about speed only\n";
    args.refs = args.queries = kFallbackDir;
    source = "opencv-doc sample images (fallback)";
  }
  const cv::Size size(args.width, args.height);
  std::vector<cv::Mat> reference_frames, query_frames;
  Status status = LoadFramesResized(args.refs, 2, 0, args.keyframes, size, &reference_frames);
  if (status.ok()) status = LoadFramesResized(args.queries, 2, 1, args.queries_count, size, &query_frames);
  if (!status.ok()) return Fail(status);

  FeatureExtractor extractor;
  KeyframeSet keyframes;
  {
    ProgressBar progress("keyframes", args.keyframes);
    for (const cv::Mat& frame : reference_frames) {
      FeatureSet features;
      ExtractionStats stats = extractor.Extract(frame, &features);
      if (!stats.status.ok()) return Fail(stats.status);
      status = keyframes.Add(std::move(features));
      if (!status.ok()) return Fail(status);
      progress.Advance();
    }
  }
  KeyframeIndex index;
  const auto build_start = std::chrono::steady_clock::now();
  status = index.Build(keyframes);
  if (!status.ok()) return Fail(status);
  const double index_build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - build_start).count();

  LocalizerOptions window_options;  // Method III, the paper's choice for repeat
  SegmentLocalizer window(&keyframes, window_options);
  LocalizerOptions global_options;
  global_options.method = LocalizationMethod::kInlierCount;
  SegmentLocalizer indexed(&keyframes, global_options);
  indexed.SetIndex(&index);
  SegmentLocalizer exhaustive(&keyframes, global_options);

  std::vector<double> extract_ms, window_ms, step_ms, global_ms, exhaustive_ms;
  int global_right = 0, exhaustive_right = 0;
  double features_per_query = 0;
  {
    ProgressBar progress("queries", args.queries_count);
    for (int q = 0; q < args.queries_count; ++q) {
      // Query 2q+1 of the walk lies in segment q of the route (modulo
      // cycling through a short folder).
      const int truth = q % keyframes.segment_count();
      FeatureSet features;
      const double extract = MedianMs(5, [&] { extractor.Extract(query_frames[q], &features); });
      features_per_query += static_cast<double>(features.size());
      const double w = MedianMs(5, [&] { window.LocalizeWindow(features, truth, 1); });
      extract_ms.push_back(extract);
      window_ms.push_back(w);
      step_ms.push_back(extract + w);
      LocalizationResult g;
      global_ms.push_back(MedianMs(3, [&] { g = indexed.LocalizeGlobal(features); }));
      global_right += std::abs(g.best_segment - truth) <= 1 ? 1 : 0;
      LocalizationResult e;
      exhaustive_ms.push_back(MedianMs(1, [&] { e = exhaustive.LocalizeGlobal(features); }));
      exhaustive_right += std::abs(e.best_segment - truth) <= 1 ? 1 : 0;
      progress.Advance();
    }
  }
  const double n = args.queries_count;
  nlohmann::json out = {
      {"source", source},
      {"width", args.width},
      {"height", args.height},
      {"keyframes", keyframes.size()},
      {"features_per_query", features_per_query / n},
      {"extract_ms", Median(extract_ms)},
      {"window_ms", Median(window_ms)},
      {"window_step_ms", Median(step_ms)},
      {"global_ms", Median(global_ms)},
      {"global_exhaustive_ms", Median(exhaustive_ms)},
      {"global_success_pm1", global_right / n},
      {"global_exhaustive_success_pm1", exhaustive_right / n},
      {"index_build_ms", index_build_ms},
      {"vocabulary", index.vocabulary_size()},
  };
  if (args.json) {
    std::cout << out.dump() << "\n";
    return kExitOk;
  }
  std::cout << fmt::format(
      "{} keyframes at {}x{} from {}, {} queries (~{:.0f} features)\n"
      "  extract (detect + describe)        {:7.2f} ms\n"
      "  window, 3 segments (Method III)    {:7.2f} ms   (+ extract = {:.2f} ms)\n"
      "  global via keyframe index          {:7.2f} ms   right within 1 segment: {:.0f} %\n"
      "  global, every segment (exhaustive) {:7.2f} ms   right within 1 segment: {:.0f} %\n"
      "  index build ({} words)           {:7.0f} ms\n",
      keyframes.size(), args.width, args.height, source, args.queries_count, features_per_query / n, Median(extract_ms),
      Median(window_ms), Median(step_ms), Median(global_ms), 100 * global_right / n, Median(exhaustive_ms),
      100 * exhaustive_right / n, index.vocabulary_size(), index_build_ms);
  return kExitOk;
}

}  // namespace

void AddBenchLocalizeCommand(CLI::App& bench, int* exit_code) {
  auto args = std::make_shared<LocalizeBenchArgs>();
  CLI::App* cmd =
      bench.add_subcommand("localize", "Window and global localization on a real route (gardens-point by default)");
  cmd->add_option("--refs", args->refs, "Route images (default: <shared data>/gardens-point/day_right)");
  cmd->add_option("--queries", args->queries, "Query images (default: .../gardens-point/day_left)");
  cmd->add_option("--keyframes", args->keyframes, "Keyframes: every second route image")
      ->check(CLI::Range(3, 100000))
      ->capture_default_str();
  cmd->add_option("--queries-count", args->queries_count, "Queries timed")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunLocalizeBench(*args); });
}

}  // namespace retrace::cli

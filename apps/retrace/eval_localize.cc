// `retrace eval localize`: the seed paper's Section 4.4 protocol (and a
// place-recognition protocol) on two folders of images, for Methods I-III,
// retrace's inlier count, the sequential filter and whole-image NCC.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "apps/retrace/bench_support.h"
#include "apps/retrace/cli_support.h"
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/eval_command.h"
#include "apps/retrace/plots.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/difference_rate.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/localization/segment_localizer.h"
#include "retrace/localization/sequential_localizer.h"

namespace retrace::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct LocalizeArgs {
  std::string refs;
  std::string queries;
  std::string protocol = "segment";
  std::string report;
  int first = 0;  // 0 = all images
  KeyframeIndexOptions index;
  int candidates = LocalizerOptions{}.global_candidates;
  bool json = false;
};

// The methods in the order of the table; "key" is the JSON key.
enum Mode { kMethod1, kMethod2, kMethod3, kInliers, kIndexed, kSequential, kNcc, kModeCount };
constexpr std::array<const char*, kModeCount> kModeKey = {"method1", "method2",    "method3", "inliers",
                                                          "indexed", "sequential", "ncc"};
constexpr std::array<const char*, kModeCount> kModeTitle = {
    "Method I (Eq. 1)", "Method II (Eq. 2)", "Method III (Eq. 9)", "inlier count",
    "index + inliers",  "sequential (HMM)",  "NCC (Eq. 11)"};

struct Query {
  int frame = 0;  // index in the queries folder
  int truth = 0;  // segment (segment protocol) or place/keyframe (place protocol)
};

struct ModeTally {
  int exact = 0;
  int within_one = 0;
  double entropy_sum = 0;
  std::vector<double> milliseconds;
  cv::Mat scores;  // queries x segments
};

double Ms(Clock::time_point since) { return std::chrono::duration<double, std::milli>(Clock::now() - since).count(); }

// Segment protocol: truth is the segment; place protocol: query i is right
// when the winning segment has keyframe i as one of its ends.
bool Correct(bool place, int truth, int segment, int slack) {
  if (segment < 0) return false;
  if (!place) return std::abs(segment - truth) <= slack;
  return segment >= truth - 1 - slack && segment <= truth + slack;
}

int ArgMax(const cv::Mat& row) {
  cv::Point at;
  double high = 0;
  cv::minMaxLoc(row, nullptr, &high, nullptr, &at);
  return high > 0 ? at.x : -1;
}

Status WriteReport(const LocalizeArgs& args, const std::vector<Query>& queries,
                   const std::array<ModeTally, kModeCount>& tally, const nlohmann::json& summary, bool place,
                   int segments) {
  namespace fs = std::filesystem;
  std::error_code error;
  fs::create_directories(args.report, error);
  if (error) return Status::IoError("cannot create report folder " + args.report + ": " + error.message());
  const fs::path dir(args.report);
  std::ofstream md(dir / "table.md");
  std::ofstream csv(dir / "table.csv");
  if (!md || !csv) return Status::IoError("cannot write the table in " + args.report);
  md << fmt::format("refs `{}`, queries `{}`, protocol {}, {} queries, {} segments\n\n", args.refs, args.queries,
                    args.protocol, queries.size(), segments);
  md << "| method | success | success +-1 | mean entropy (bits) | median ms/query |\n"
        "| --- | ---: | ---: | ---: | ---: |\n";
  csv << "method,success,success_pm1,entropy,ms_per_query\n";
  for (int m = 0; m < kModeCount; ++m) {
    const nlohmann::json& row = summary[kModeKey[m]];
    md << fmt::format("| {} | {:.1f} % | {:.1f} % | {:.3f} | {:.2f} |\n", kModeTitle[m],
                      100 * row["success"].get<double>(), 100 * row["success_pm1"].get<double>(),
                      row["entropy"].get<double>(), row["ms_per_query"].get<double>());
    csv << fmt::format("{},{:.4f},{:.4f},{:.4f},{:.3f}\n", kModeKey[m], row["success"].get<double>(),
                       row["success_pm1"].get<double>(), row["entropy"].get<double>(),
                       row["ms_per_query"].get<double>());
  }
  std::vector<cv::Point> truth_marks;
  for (int q = 0; q < static_cast<int>(queries.size()); ++q) {
    truth_marks.emplace_back(place ? std::max(queries[q].truth - 1, 0) : queries[q].truth, q);
  }
  for (int m = 0; m < kModeCount; ++m) {
    Status status = WriteHeatMap(
        (dir / fmt::format("heatmap_{}.png", kModeKey[m])).string(), tally[m].scores, truth_marks,
        {fmt::format("{}: score of every segment per query (row-normalised; white = truth)", kModeTitle[m]), "segment",
         "query"});
    if (!status.ok()) return status;
  }
  // Fig. 11: the score one segment gets as the vehicle crosses it.
  const int segment = segments / 2;
  std::vector<Series> curves;
  for (int m : {kMethod1, kMethod2, kMethod3, kInliers, kSequential, kNcc}) {
    Series s{kModeTitle[m], {}, {}, SeriesColour(m)};
    double high = 0;
    for (int q = 0; q < static_cast<int>(queries.size()); ++q) {
      if (std::abs(queries[q].truth - segment) > 6) continue;
      s.x.push_back(queries[q].frame);
      s.y.push_back(tally[m].scores.at<double>(q, segment));
      high = std::max(high, s.y.back());
    }
    if (high > 0) {
      for (double& y : s.y) y /= high;
    }
    curves.push_back(std::move(s));
  }
  Status status =
      WriteLinePlot((dir / "segment_curve.png").string(), curves,
                    {fmt::format("Score of segment {} as the queries pass it (each method / its max)", segment),
                     "query frame", "relative score"});
  if (!status.ok()) return status;
  std::cerr << "report written to " << args.report << " (table.md, table.csv, heatmap_*.png, "
            << "segment_curve.png)\n";
  return Status::Ok();
}

int RunLocalize(const LocalizeArgs& args) {
  const bool place = args.protocol == "place";
  std::vector<std::string> ref_paths, query_paths;
  Status status = ListImages(args.refs, &ref_paths);
  if (!status.ok()) return Fail(status.WithContext("--refs"));
  status = ListImages(args.queries, &query_paths);
  if (!status.ok()) return Fail(status.WithContext("--queries"));
  if (args.first > 0) {
    ref_paths.resize(std::min<std::size_t>(ref_paths.size(), args.first));
    query_paths.resize(std::min<std::size_t>(query_paths.size(), args.first));
  }

  std::vector<int> keyframe_frames;
  for (int i = 0; i < static_cast<int>(ref_paths.size()); i += place ? 1 : 2) {
    keyframe_frames.push_back(i);
  }
  if (keyframe_frames.size() < 2) return Fail("--refs: need at least 2 keyframes (3 images)");
  std::vector<Query> queries;
  if (place) {
    for (int i = 0; i < static_cast<int>(std::min(query_paths.size(), keyframe_frames.size())); ++i) {
      queries.push_back({i, i});
    }
  } else {
    // Query i (odd) lies between keyframes (i-1)/2 and (i+1)/2.
    for (int i = 1; i < static_cast<int>(query_paths.size()); i += 2) {
      if ((i + 1) / 2 < static_cast<int>(keyframe_frames.size())) queries.push_back({i, (i - 1) / 2});
    }
  }
  if (queries.empty()) return Fail("--queries: no query falls inside the route");

  FeatureExtractor extractor;
  const DifferenceRateOptions ncc_options;
  KeyframeSet keyframes;
  cv::Size taught_size;
  {
    ProgressBar progress("keyframes", static_cast<int>(keyframe_frames.size()));
    for (int frame : keyframe_frames) {
      cv::Mat image;
      status = taught_size.area() > 0 ? ReadImageAtSize(ref_paths[frame], taught_size, &image)
                                      : ReadImage(ref_paths[frame], &image);
      if (!status.ok()) return Fail(status);
      taught_size = image.size();
      FeatureSet features;
      ExtractionStats stats = extractor.Extract(image, &features);
      if (!stats.status.ok()) return Fail(stats.status.WithContext(ref_paths[frame]));
      cv::Mat thumbnail;
      status = MakeDifferenceThumbnail(image, ncc_options, &thumbnail);
      if (!status.ok()) return Fail(status);
      status = keyframes.Add(std::move(features), thumbnail);
      if (!status.ok()) return Fail(status);
      progress.Advance();
    }
  }
  const int segments = keyframes.segment_count();

  LocalizerOptions plain_options;
  plain_options.method = LocalizationMethod::kMethodI;
  LocalizerOptions sized_options;
  sized_options.method = LocalizationMethod::kMethodIII;
  SegmentLocalizer plain(&keyframes, plain_options);
  SegmentLocalizer sized(&keyframes, sized_options);
  KeyframeIndex index;
  status = index.Build(keyframes, args.index);
  if (!status.ok()) return Fail(status);
  LocalizerOptions indexed_options;
  indexed_options.method = LocalizationMethod::kInlierCount;
  indexed_options.global_candidates = args.candidates;
  SegmentLocalizer indexed(&keyframes, indexed_options);
  indexed.SetIndex(&index);
  SequentialLocalizer sequential;
  status = sequential.Reset(segments);
  if (!status.ok()) return Fail(status);

  std::array<ModeTally, kModeCount> tally;
  for (ModeTally& t : tally) t.scores = cv::Mat::zeros(static_cast<int>(queries.size()), segments, CV_64F);
  std::vector<double> extract_ms, match_ms, filter_ms;
  std::vector<double> thumb_d(keyframes.size());
  {
    ProgressBar progress("queries", static_cast<int>(queries.size()));
    for (int q = 0; q < static_cast<int>(queries.size()); ++q) {
      cv::Mat image;
      status = ReadImageAtSize(query_paths[queries[q].frame], taught_size, &image);
      if (!status.ok()) return Fail(status);
      FeatureSet features;
      ExtractionStats stats = extractor.Extract(image, &features);
      if (!stats.status.ok()) return Fail(stats.status.WithContext(query_paths[queries[q].frame]));
      extract_ms.push_back(stats.total_milliseconds);

      LocalizationResult one = plain.LocalizeGlobal(features);
      if (!one.status.ok()) return Fail(one.status);
      tally[kMethod1].milliseconds.push_back(one.total_milliseconds);
      LocalizationResult three = sized.LocalizeGlobal(features);
      if (!three.status.ok()) return Fail(three.status);
      for (int m : {kMethod2, kMethod3, kInliers}) tally[m].milliseconds.push_back(three.total_milliseconds);
      match_ms.push_back(three.match_milliseconds);
      filter_ms.push_back(three.filter_milliseconds);
      for (int s = 0; s < segments; ++s) {
        tally[kMethod1].scores.at<double>(q, s) = one.scores[s];
        tally[kMethod2].scores.at<double>(q, s) = ScoreSegment(LocalizationMethod::kMethodII, three.evidence[s]);
        tally[kMethod3].scores.at<double>(q, s) = three.scores[s];
        tally[kInliers].scores.at<double>(q, s) = ScoreSegment(LocalizationMethod::kInlierCount, three.evidence[s]);
      }
      LocalizationResult fast = indexed.LocalizeGlobal(features);
      if (!fast.status.ok()) return Fail(fast.status);
      tally[kIndexed].milliseconds.push_back(fast.total_milliseconds);
      for (std::size_t i = 0; i < fast.candidates.size(); ++i) {
        tally[kIndexed].scores.at<double>(q, fast.candidates[i]) = fast.scores[i];
      }
      const auto hmm_start = Clock::now();
      std::vector<double> observation(tally[kInliers].scores.ptr<double>(q),
                                      tally[kInliers].scores.ptr<double>(q) + segments);
      SequentialUpdate update = sequential.Update(three.candidates, observation);
      if (!update.status.ok()) return Fail(update.status);
      tally[kSequential].milliseconds.push_back(three.total_milliseconds + Ms(hmm_start));
      for (int s = 0; s < segments; ++s) tally[kSequential].scores.at<double>(q, s) = sequential.belief()[s];

      const auto ncc_start = Clock::now();
      cv::Mat thumbnail;
      status = MakeDifferenceThumbnail(image, ncc_options, &thumbnail);
      if (!status.ok()) return Fail(status);
      for (int k = 0; k < keyframes.size(); ++k) thumb_d[k] = DifferenceRate(keyframes.thumbnail(k), thumbnail);
      for (int s = 0; s < segments; ++s) {
        tally[kNcc].scores.at<double>(q, s) = 0.5 * (thumb_d[s] + thumb_d[s + 1]);
      }
      tally[kNcc].milliseconds.push_back(Ms(ncc_start));

      for (int m = 0; m < kModeCount; ++m) {
        const cv::Mat row = tally[m].scores.row(q);
        const int best = ArgMax(row);
        tally[m].exact += Correct(place, queries[q].truth, best, 0) ? 1 : 0;
        tally[m].within_one += Correct(place, queries[q].truth, best, 1) ? 1 : 0;
        tally[m].entropy_sum += ScoreEntropy(std::span<const double>(row.ptr<double>(), segments));
      }
      progress.Advance();
    }
  }

  nlohmann::json out;
  const double n = static_cast<double>(queries.size());
  for (int m = 0; m < kModeCount; ++m) {
    out[kModeKey[m]] = {{"success", tally[m].exact / n},
                        {"success_pm1", tally[m].within_one / n},
                        {"entropy", tally[m].entropy_sum / n},
                        {"ms_per_query", Median(tally[m].milliseconds)}};
  }
  out["queries"] = queries.size();
  out["segments"] = segments;
  out["protocol"] = args.protocol;
  out["extract_ms_per_query"] = Median(extract_ms);
  out["match_ms_per_query"] = Median(match_ms);
  out["filter_ms_per_query"] = Median(filter_ms);
  out["image_width"] = taught_size.width;
  out["image_height"] = taught_size.height;

  if (args.json) {
    std::cout << out.dump() << "\n";
  } else {
    std::cout << fmt::format("{} queries, {} segments, {} protocol, images {}x{}\n", queries.size(), segments,
                             args.protocol, taught_size.width, taught_size.height);
    for (int m = 0; m < kModeCount; ++m) {
      const nlohmann::json& row = out[kModeKey[m]];
      std::cout << fmt::format("  {:<20} success {:5.1f} %  +-1 {:5.1f} %  entropy {:.3f}  {:.2f} ms\n", kModeTitle[m],
                               100 * row["success"].get<double>(), 100 * row["success_pm1"].get<double>(),
                               row["entropy"].get<double>(), row["ms_per_query"].get<double>());
    }
  }
  if (!args.report.empty()) {
    status = WriteReport(args, queries, tally, out, place, segments);
    if (!status.ok()) return Fail(status);
  }
  return kExitOk;
}

}  // namespace

void AddEvalLocalizeCommand(CLI::App& eval, int* exit_code) {
  auto args = std::make_shared<LocalizeArgs>();
  CLI::App* cmd =
      eval.add_subcommand("localize", "Localize query images along a route of reference images (Section 4.4)");
  cmd->add_option("--refs", args->refs, "Folder of reference images (the taught route)")->required();
  cmd->add_option("--queries", args->queries, "Folder of query images, same names/order")->required();
  cmd->add_option("--protocol", args->protocol,
                  "segment: even refs are keyframes, odd queries are scored against the segment "
                  "between their neighbours (the paper's); place: every ref is a keyframe")
      ->check(CLI::IsMember({"segment", "place"}))
      ->capture_default_str();
  cmd->add_option("--report", args->report, "Folder for table.md, table.csv and the plots (not written when empty)");
  cmd->add_option("--first", args->first, "Use only the first N images of each folder (0 = all)")->check(NonNegative());
  cmd->add_option("--vocabulary", args->index.vocabulary_size, "Words in the keyframe index used by the 'indexed' mode")
      ->capture_default_str();
  cmd->add_option("--candidates", args->candidates, "Segments the index proposes for verification ('indexed' mode)")
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunLocalize(*args); });
}

}  // namespace retrace::cli

// `retrace eval heading`: the heading-registration protocol of Krajnik et
// al. (RAS 2017) on pairs of same-named images: estimate the horizontal
// pixel shift of the scene between the two photos of each place by
// histogram voting over matched features, and count an estimate wrong when
// it is more than 35 px from the truth. Ours is measured beside OpenCV's ORB
// and SIFT in the same run.
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/features2d.hpp>

#include "apps/retrace/bench_support.h"
#include "apps/retrace/cli_support.h"
#include "apps/retrace/eval_command.h"
#include "apps/retrace/grief_training.h"
#include "apps/retrace/heading_registration.h"
#include "apps/retrace/plots.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/features/star_detector.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace::cli {
namespace {

struct HeadingArgs {
  std::string refs;
  std::string queries;
  std::string truth;
  std::string report;
  ShiftVoteOptions vote;
  int features = 1600;
  std::string detector = "fast-hessian";  // or "star"
  double threshold = 100;  // Hessian threshold: low enough to reach `features`
  double tolerance = 35;
  int kernel = 9;
  int grief_generations = 0;
  std::uint64_t grief_seed = GriefOptions{}.seed;
  int pattern_draws = 0;  // also score retrace with this many random BRIEF patterns
  // Train the pattern on other folders instead of cross-validating on
  // these: pairs of same-named images, their shift estimated with the
  // default pattern (no truth needed), every grief_train_step-th pair.
  std::string grief_train_refs, grief_train_queries;
  int grief_train_step = 1;
  bool per_pair = false;
  bool peers = true;
  int first = 0;
  bool json = false;
};

using Extract = std::function<Status(const cv::Mat&, Detected*)>;

struct Tally {
  std::string name;
  Extract extract;
  int wrong = 0;  // the rest is filled while running
  int pairs = 0;
  std::vector<double> abs_errors;
  std::vector<double> estimates;
  double matches = 0;
  bool pattern_draw = false;  // retrace with a random pattern: reported in aggregate
};

Status ReadTruth(const std::string& path, std::vector<double>* dx) {
  std::ifstream in(path);
  if (!in) return Status::NotFound("cannot open --truth " + path);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream fields(line);
    double x = 0, y = 0;
    if (!(fields >> x >> y) || !std::isfinite(x)) {
      return Status::CorruptData(fmt::format("{} line {}: expected 'dx dy', got '{}'", path, number, line));
    }
    dx->push_back(x);
  }
  if (dx->empty()) return Status::CorruptData(path + " holds no displacements");
  return Status::Ok();
}

int RunHeading(const HeadingArgs& args) {
  std::vector<std::string> refs, queries;
  Status status = ListImages(args.refs, &refs);
  if (!status.ok()) return Fail(status.WithContext("--refs"));
  status = ListImages(args.queries, &queries);
  if (!status.ok()) return Fail(status.WithContext("--queries"));
  std::vector<double> truth;
  status = ReadTruth(args.truth, &truth);
  if (!status.ok()) return Fail(status);
  std::size_t count = std::min({refs.size(), queries.size(), truth.size()});
  if (args.first > 0) count = std::min<std::size_t>(count, args.first);
  if (refs.size() != queries.size() || truth.size() < std::min(refs.size(), queries.size())) {
    std::cerr << fmt::format("note: {} refs, {} queries, {} displacements; using the first {}\n",
                             refs.size(), queries.size(), truth.size(), count);
  }

  FeatureExtractorOptions ours_options;
  ours_options.detector.hessian_threshold = args.threshold;
  ours_options.detector.max_keypoints = args.features;
  ours_options.descriptor.kernel_size = args.kernel;
  status = ours_options.Check();
  if (!status.ok()) return Fail(status);
  StarOptions star_options;
  star_options.max_keypoints = args.features;
  const bool star = args.detector == "star";
  auto ours = [star, &star_options](const FeatureExtractorOptions& options) -> Extract {
    if (star) {
      auto detector = std::make_shared<StarDetector>(star_options);
      auto brief = std::make_shared<BriefExtractor>(options.descriptor);
      return [detector, brief](const cv::Mat& image, Detected* out) {
        FeatureSet f;
        StarDetectionStats detected = detector->Detect(image, &f.keypoints);
        if (!detected.status.ok()) return detected.status;
        DescribeStats described = brief->Compute(image, &f.keypoints, &f.descriptors);
        if (!described.status.ok()) return described.status;
        *out = FromFeatureSet(f);
        return Status::Ok();
      };
    }
    auto extractor = std::make_shared<FeatureExtractor>(options);
    return [extractor](const cv::Mat& image, Detected* out) {
      FeatureSet f;
      ExtractionStats stats = extractor->Extract(image, &f);
      if (!stats.status.ok()) return stats.status;
      *out = FromFeatureSet(f);
      return Status::Ok();
    };
  };
  std::vector<Tally> tallies;
  tallies.push_back(Tally{"retrace", ours(ours_options), 0, 0, {}, {}, 0});
  // The committed pattern is one draw; the same detector and voting with
  // other draws of its distribution say how much a figure owes to it.
  for (int k = 1; k <= args.pattern_draws; ++k) {
    FeatureExtractorOptions drawn = ours_options;
    drawn.descriptor.pattern = std::make_shared<const BriefPattern>(RandomBriefPattern(static_cast<std::uint64_t>(k)));
    tallies.push_back(Tally{fmt::format("draw{}", k), ours(drawn), 0, 0, {}, {}, 0, true});
  }
  if (args.peers) {
    auto opencv = [](cv::Ptr<cv::Feature2D> feature) {
      return [feature](const cv::Mat& image, Detected* out) {
        std::vector<cv::KeyPoint> keypoints;
        feature->detectAndCompute(image, cv::noArray(), keypoints, out->descriptors);
        out->points.clear();
        for (const cv::KeyPoint& k : keypoints) out->points.push_back(k.pt);
        return Status::Ok();
      };
    };
    tallies.push_back(Tally{"orb", opencv(cv::ORB::create(args.features)), 0, 0, {}, {}, 0});
    tallies.push_back(Tally{"sift", opencv(cv::SIFT::create(args.features)), 0, 0, {}, {}, 0});
  }

  std::vector<TrainingPair> training;
  FastHessianDetector detector(ours_options.detector);
  StarDetector star_detector(star_options);
  const bool fuse_image = args.vote.image_weight > 0;
  // `curve`: the pair's whole-image cue when already computed, else null.
  auto make_pair = [&](const cv::Mat& ref, const cv::Mat& query, double dx, const ShiftCurve* curve,
                       TrainingPair* pair) {
    if (curve != nullptr) {
      pair->image = *curve;
    } else if (fuse_image) {
      if (Status made = ComputeShiftCurve(ref, query, ImageShiftOptions{}, &pair->image); !made.ok()) return made;
    }
    pair->a = std::make_shared<IntegralImage>();
    pair->b = std::make_shared<IntegralImage>();
    Status made = pair->a->Compute(ref);
    if (made.ok()) made = pair->b->Compute(query);
    if (!made.ok()) return made;
    if (star) {
      made = star_detector.Detect(ref, &pair->keypoints_a).status;
      if (made.ok()) made = star_detector.Detect(query, &pair->keypoints_b).status;
      if (!made.ok()) return made;
    } else {
      detector.Detect(*pair->a, &pair->keypoints_a);
      detector.Detect(*pair->b, &pair->keypoints_b);
    }
    pair->dx = dx;
    return Status::Ok();
  };
  // The whole image alone, as the cue fused in with --image-weight.
  Tally image_only{"image", nullptr, 0, 0, {}, {}, 0};
  {
    ProgressBar progress("pairs", static_cast<int>(count));
    for (std::size_t i = 0; i < count; ++i) {
      cv::Mat ref, query;
      status = ReadImage(refs[i], &ref);
      if (status.ok()) status = ReadImageAtSize(queries[i], ref.size(), &query);
      if (!status.ok()) return Fail(status);
      ShiftCurve curve;
      if (fuse_image) {
        status = ComputeShiftCurve(ref, query, ImageShiftOptions{}, &curve);
        if (!status.ok()) return Fail(status.WithContext(refs[i]));
        const double peak = curve.Peak();
        const double error = std::abs(peak - truth[i]);
        image_only.wrong += error > args.tolerance ? 1 : 0;
        image_only.abs_errors.push_back(error);
        image_only.estimates.push_back(peak);
        ++image_only.pairs;
      }
      if (args.grief_generations > 0) {
        TrainingPair pair;
        status = make_pair(ref, query, truth[i], &curve, &pair);
        if (!status.ok()) return Fail(status);
        training.push_back(std::move(pair));
      }
      for (Tally& t : tallies) {
        Detected a, b;
        status = t.extract(ref, &a);
        if (status.ok()) status = t.extract(query, &b);
        if (!status.ok()) return Fail(status.WithContext(t.name));
        const auto pairs = MatchForHeading(a, b, args.vote);
        const double estimate = EstimateShift(a, b, pairs, args.vote, &curve);
        const double error = std::isfinite(estimate) ? std::abs(estimate - truth[i]) : 1e9;
        t.wrong += error > args.tolerance ? 1 : 0;
        if (args.per_pair) {
          std::cerr << fmt::format("{} pair {}: estimate {:.1f} px, truth {:.1f} px{}\n", t.name, i,
                                   estimate, truth[i], error > args.tolerance ? "  WRONG" : "");
        }
        t.abs_errors.push_back(error);
        t.estimates.push_back(estimate);
        t.matches += static_cast<double>(pairs.size());
        ++t.pairs;
      }
      progress.Advance();
    }
  }

  auto figures = [](const Tally& t) {
    return nlohmann::json{{"error_rate", t.pairs ? static_cast<double>(t.wrong) / t.pairs : 0.0},
                          {"pairs", t.pairs},
                          {"median_abs_error_px", Median(t.abs_errors)},
                          {"mean_matches", t.pairs ? t.matches / t.pairs : 0.0}};
  };
  nlohmann::json out = figures(tallies[0]);
  if (fuse_image) out["image"] = figures(image_only);
  std::vector<double> draw_rates;
  for (std::size_t k = 1; k < tallies.size(); ++k) {
    if (!tallies[k].pattern_draw) {
      out[tallies[k].name] = figures(tallies[k]);
    } else if (tallies[k].pairs > 0) {
      draw_rates.push_back(static_cast<double>(tallies[k].wrong) / tallies[k].pairs);
    }
  }
  if (!draw_rates.empty()) {
    const auto [lowest, highest] = std::minmax_element(draw_rates.begin(), draw_rates.end());
    out["pattern_draws"] = {{"error_rates", draw_rates},
                            {"seeds", fmt::format("1-{}", draw_rates.size())},
                            {"mean", std::accumulate(draw_rates.begin(), draw_rates.end(), 0.0) /
                                         static_cast<double>(draw_rates.size())},
                            {"min", *lowest},
                            {"max", *highest}};
  }
  if (args.grief_generations > 0 && !args.grief_train_refs.empty()) {
    // Train on other images, score on these: nothing scored was seen.
    std::vector<std::string> train_refs, train_queries;
    status = ListImages(args.grief_train_refs, &train_refs);
    if (status.ok()) status = ListImages(args.grief_train_queries, &train_queries);
    if (!status.ok()) return Fail(status.WithContext("--grief-train-refs/--grief-train-queries"));
    const std::size_t train_count = std::min(train_refs.size(), train_queries.size());
    GriefOptions grief;
    grief.generations = args.grief_generations;
    grief.tolerance = args.tolerance;
    grief.vote = args.vote;
    grief.descriptor = ours_options.descriptor;
    grief.seed = args.grief_seed;
    grief.select_by_agreement = true;
    std::vector<TrainingPair> others;
    ProgressBar progress("GRIEF training pairs", static_cast<int>(train_count));
    for (std::size_t i = 0; i < train_count; i += static_cast<std::size_t>(args.grief_train_step)) {
      cv::Mat ref, query;
      status = ReadImage(train_refs[i], &ref);
      if (status.ok()) status = ReadImageAtSize(train_queries[i], ref.size(), &query);
      TrainingPair pair;
      if (status.ok()) status = make_pair(ref, query, 0, nullptr, &pair);
      if (!status.ok()) return Fail(status);
      pair.dx = EstimatePairShift(pair, DefaultBriefPattern(), grief);
      if (std::isfinite(pair.dx)) others.push_back(std::move(pair));
      for (int k = 0; k < args.grief_train_step; ++k) progress.Advance();
    }
    std::cerr << fmt::format("GRIEF: training on {} pairs of {} ({} generations)\n", others.size(),
                             args.grief_train_refs, grief.generations);
    const GriefResult trained = TrainGriefPattern(others, DefaultBriefPattern(), grief);
    if (!trained.status.ok()) return Fail(trained.status);
    const double error = HeadingErrorRate(training, trained.pattern, grief);
    out["grief_transfer"] = {{"error_rate", error},
                             {"pairs", training.size()},
                             {"train_pairs", others.size()},
                             {"train_error_start", trained.error_rate_by_generation.front()},
                             {"train_error_best", trained.error_rate_by_generation[trained.best_generation]},
                             {"best_generation", trained.best_generation},
                             {"train_right_fraction_start", trained.right_fraction_by_generation.front()},
                             {"train_right_fraction_best", trained.right_fraction_by_generation[trained.best_generation]},
                             {"generations", grief.generations},
                             {"seed", grief.seed},
                             {"error_rate_default_pattern", out["error_rate"]}};
    if (!args.json) {
      std::cout << fmt::format("grief    error rate {:5.1f} % over {} pairs (trained on {} pairs of {})\n",
                               100 * error, training.size(), others.size(), args.grief_train_refs);
    }
  } else if (args.grief_generations > 0) {
    // Two-fold cross-validation: a pattern trained on the even places is
    // scored on the odd ones and vice versa, so no place is scored by a
    // pattern that saw it.
    std::vector<TrainingPair> folds[2];
    for (std::size_t i = 0; i < training.size(); ++i) folds[i % 2].push_back(training[i]);
    GriefOptions grief;
    grief.generations = args.grief_generations;
    grief.tolerance = args.tolerance;
    grief.vote = args.vote;
    grief.descriptor = ours_options.descriptor;
    grief.seed = args.grief_seed;
    double held_out_wrong = 0;
    nlohmann::json fold_json = nlohmann::json::array();
    for (int f = 0; f < 2; ++f) {
      std::cerr << fmt::format("GRIEF: training on fold {} ({} pairs, {} generations)\n", f,
                               folds[f].size(), grief.generations);
      const GriefResult trained = TrainGriefPattern(folds[f], DefaultBriefPattern(), grief);
      if (!trained.status.ok()) return Fail(trained.status);
      const double held_out = HeadingErrorRate(folds[1 - f], trained.pattern, grief);
      const double baseline = HeadingErrorRate(folds[1 - f], DefaultBriefPattern(), grief);
      held_out_wrong += held_out * static_cast<double>(folds[1 - f].size());
      fold_json.push_back({{"train_error_start", trained.error_rate_by_generation.front()},
                           {"train_error_best", trained.error_rate_by_generation[trained.best_generation]},
                           {"best_generation", trained.best_generation},
                           {"held_out_error", held_out},
                           {"held_out_error_default_pattern", baseline}});
    }
    out["grief_cv"] = {{"error_rate", held_out_wrong / static_cast<double>(training.size())},
                       {"pairs", training.size()},
                       {"generations", grief.generations},
                       {"seed", grief.seed},
                       {"folds", fold_json}};
    if (!args.json) {
      std::cout << fmt::format("grief    error rate {:5.1f} % over {} pairs (2-fold cross-validated)\n",
                               100 * out["grief_cv"]["error_rate"].get<double>(), training.size());
    }
  }
  out["matching"] = args.vote.matching;
  out["ratio"] = args.vote.ratio;
  out["window_px"] = args.vote.window;
  out["refine_px"] = args.vote.refine;
  out["image_weight"] = args.vote.image_weight;
  out["features"] = args.features;
  out["detector"] = args.detector;
  out["tolerance_px"] = args.tolerance;
  if (args.json) {
    std::cout << out.dump() << "\n";
  } else {
    for (const Tally& t : tallies) {
      if (t.pattern_draw) continue;
      const nlohmann::json f = figures(t);
      std::cout << fmt::format("{:<8} error rate {:5.1f} % over {} pairs, median |error| {:.1f} px, "
                               "{:.0f} matches per pair\n",
                               t.name, 100 * f["error_rate"].get<double>(), t.pairs,
                               f["median_abs_error_px"].get<double>(),
                               f["mean_matches"].get<double>());
    }
    if (fuse_image) {
      std::cout << fmt::format("(feature figures above fused with the whole image at weight {}; the whole "
                               "image alone: error rate {:5.1f} %)\n",
                               args.vote.image_weight, 100 * out["image"]["error_rate"].get<double>());
    }
    if (out.contains("pattern_draws")) {
      const nlohmann::json& d = out["pattern_draws"];
      std::cout << fmt::format("retrace with {} random BRIEF patterns: error rate mean {:.1f} %, "
                               "range {:.1f}-{:.1f} %\n",
                               draw_rates.size(), 100 * d["mean"].get<double>(), 100 * d["min"].get<double>(),
                               100 * d["max"].get<double>());
    }
  }
  if (!args.report.empty()) {
    std::error_code error;
    std::filesystem::create_directories(args.report, error);
    std::vector<Series> series;
    Series truth_series{"truth dx", {}, {}, cv::Scalar(0, 0, 0)};
    for (std::size_t i = 0; i < count; ++i) {
      truth_series.x.push_back(static_cast<double>(i));
      truth_series.y.push_back(truth[i]);
    }
    series.push_back(truth_series);
    for (std::size_t k = 0; k < tallies.size(); ++k) {
      if (tallies[k].pattern_draw) continue;
      Series s{tallies[k].name, {}, {}, SeriesColour(static_cast<int>(k))};
      for (std::size_t i = 0; i < count; ++i) {
        s.x.push_back(static_cast<double>(i));
        s.y.push_back(std::clamp(tallies[k].estimates[i], -1.0 * 1024, 1.0 * 1024));
      }
      series.push_back(std::move(s));
    }
    status = WriteLinePlot((std::filesystem::path(args.report) / "heading_shift.png").string(), series,
                           {"Estimated vs true horizontal shift per place", "place", "dx (px)"});
    if (!status.ok()) return Fail(status);
    std::cerr << "report written to " << args.report << "/heading_shift.png\n";
  }
  return kExitOk;
}

}  // namespace

void AddEvalHeadingCommand(CLI::App& eval, int* exit_code) {
  auto args = std::make_shared<HeadingArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "heading", "Heading registration between two seasons (Krajnik et al. protocol)");
  cmd->add_option("--refs", args->refs, "Folder of reference images")->required();
  cmd->add_option("--queries", args->queries, "Folder of query images, same order")->required();
  cmd->add_option("--truth", args->truth, "Text file, line i = 'dx dy' of pair i")->required();
  cmd->add_option("--features", args->features, "Features per image (all detectors)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--detector", args->detector,
                  "retrace's detector: fast-hessian (SURF's, the seed paper's) or star (CenSurE, "
                  "OpenCV StarDetector's filters)")
      ->check(CLI::IsMember({"fast-hessian", "star"}))
      ->capture_default_str();
  cmd->add_option("--threshold", args->threshold, "Hessian threshold of retrace's detector")
      ->capture_default_str();
  cmd->add_option("--matching", args->vote.matching, "ratio, symmetric, mutual or mutual-ratio")
      ->check(CLI::IsMember({"ratio", "symmetric", "mutual", "mutual-ratio"}))
      ->capture_default_str();
  cmd->add_option("--ratio", args->vote.ratio, "Nearest/second-nearest ratio")->capture_default_str();
  cmd->add_option("--refine", args->vote.refine,
                  "Refine the histogram mode to the median of the votes within this many px (0 = the protocol's mode)")
      ->capture_default_str();
  cmd->add_option("--window", args->vote.window, "Width of the sliding histogram bin, pixels")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--vertical-limit", args->vote.vertical_limit,
                  "Ignore matches whose vertical displacement reaches this many pixels")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--image-weight", args->vote.image_weight,
                  "Fuse a whole-image cue (NCC of the query's centre per shift) with the feature votes at "
                  "this weight (0 = features only, the protocol; 4 was best on stromovka)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--kernel", args->kernel, "BRIEF smoothing box side of retrace's descriptor")
      ->capture_default_str();
  cmd->add_flag("--same-sign", args->vote.same_sign,
                "Match retrace's features only to features of the same Laplacian sign");
  cmd->add_option("--tolerance", args->tolerance, "An estimate is wrong beyond this many pixels")
      ->capture_default_str();
  cmd->add_flag("!--no-peers", args->peers, "Skip the ORB and SIFT figures");
  cmd->add_option("--grief-generations", args->grief_generations,
                  "Also train a GRIEF-style BRIEF pattern for this many generations and report "
                  "its 2-fold cross-validated error (0 = off)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--grief-seed", args->grief_seed,
                  "Seed of the GRIEF search (which tests are redrawn, and how)")
      ->capture_default_str();
  auto* train_refs = cmd->add_option("--grief-train-refs", args->grief_train_refs,
                                     "Train the GRIEF pattern on these images instead and score it on --refs/"
                                     "--queries (shifts estimated, no truth needed)");
  auto* train_queries =
      cmd->add_option("--grief-train-queries", args->grief_train_queries, "Second views of --grief-train-refs");
  train_refs->needs(train_queries);
  train_queries->needs(train_refs);
  cmd->add_option("--grief-train-step", args->grief_train_step, "Use every N-th training pair")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--pattern-draws", args->pattern_draws,
                  "Also score retrace with this many random BRIEF patterns (seeds 1..N) drawn like the "
                  "committed one, and report their spread")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--first", args->first, "Use only the first N pairs (0 = all)");
  cmd->add_option("--report", args->report, "Folder for heading_shift.png");
  cmd->add_flag("--per-pair", args->per_pair, "Print every pair's estimate and truth on stderr");
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunHeading(*args); });
}

}  // namespace retrace::cli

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
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/eval_command.h"
#include "apps/retrace/eval_heading_grief.h"
#include "apps/retrace/plots.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/features/star_detector.h"
#include "retrace/heading/grief_training.h"
#include "retrace/heading/heading_cue.h"
#include "retrace/heading/heading_registration.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace::cli {
namespace {

struct HeadingArgs {
  std::string refs;
  std::string queries;
  std::string truth;
  std::string pairs;  // instead of refs / queries / truth: lines "REF QUERY dx dy"
  std::string report;
  ShiftVoteOptions vote;
  std::string matching = HeadingMatchingName(ShiftVoteOptions{}.matching);  // parsed into vote.matching
  ImageShiftOptions image_shift;  // the whole-image cue fused in with vote.image_weight
  // The cue from the reference's stored form (what a route keeps of a
  // keyframe, heading_cue.h) instead of from the reference image.
  bool stored_cue = false;
  int features = 1600;
  std::string detector = "fast-hessian";  // or "star"
  double threshold = 100;                 // Hessian threshold: low enough to reach `features`
  double tolerance = 35;
  int kernel = 9;
  // BRIEF patterns per image: the committed one plus patterns - 1 drawn
  // ones, each matched on its own, their votes pooled (EstimateShiftFromVotes).
  // 8, not the protocol's 1: one pattern's error rate on stromovka swings
  // over 17-27 % from draw to draw, and an ensemble averages that luck out
  // (docs/localization.md, "Pattern ensembles").
  int patterns = 8;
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

// One image's features as one or more views: a detector's keypoints
// described by each BRIEF pattern of an ensemble, or a peer's one set.
// View k of one image is matched only with view k of the other.
using Extract = std::function<Status(const cv::Mat&, std::vector<Detected>*)>;

// retrace's keypoints for this run: STAR from the image (it sums its own
// diamond tables) or Fast-Hessian on the image's integral image.
Status DetectOurs(bool star, StarDetector& star_detector, FastHessianDetector& fast_hessian, const cv::Mat& image,
                  const IntegralImage& integral, std::vector<Keypoint>* keypoints) {
  return star ? star_detector.Detect(image, keypoints).status : fast_hessian.Detect(integral, keypoints).status;
}

// The whole-image cue as a repeat computes it: the reference encoded as a
// route stores a keyframe's cue, decoded, and compared with the query's.
Status StoredCueCurve(const cv::Mat& ref, const cv::Mat& query, const ImageShiftOptions& options, ShiftCurve* curve) {
  ImageCue keyframe, frame;
  std::vector<std::uint8_t> stored;
  Status status = MakeImageCue(ref, options, &keyframe);
  if (status.ok()) status = EncodeImageCue(keyframe, options, &stored);
  if (status.ok()) status = DecodeImageCue(stored, options, &keyframe);
  if (status.ok()) status = MakeImageCue(query, options, &frame);
  if (status.ok()) status = CompareImageCues(keyframe, frame, options, curve);
  return status;
}

struct Tally {
  std::string name;
  Extract extract;
  int wrong = 0;  // the rest is filled while running
  int pairs = 0;
  std::vector<double> abs_errors;
  std::vector<double> estimates;
  double matches = 0;
  bool pattern_draw = false;  // retrace with a random pattern: reported in aggregate
  // With the whole-image cue fused in: pairs the feature votes alone get
  // wrong, and pairs both cues alone get wrong. The second bounds every
  // rule that picks one cue per pair: no confidence measure can fix them.
  int features_wrong = 0;
  int both_cues_wrong = 0;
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

// A pairs file: one "REF QUERY dx dy" per line, the paths relative to the
// file's folder (planetarium-months/pairs.txt); '#' starts a comment.
Status ReadPairs(const std::string& path, std::vector<std::string>* refs, std::vector<std::string>* queries,
                 std::vector<double>* dx) {
  std::ifstream in(path);
  if (!in) return Status::NotFound("cannot open --pairs " + path);
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream fields(line);
    std::string ref, query, rest;
    double x = 0, y = 0;
    if (!(fields >> ref >> query >> x >> y) || !std::isfinite(x) || !std::isfinite(y) || (fields >> rest)) {
      return Status::CorruptData(fmt::format("{} line {}: expected 'REF QUERY dx dy', got '{}'", path, number, line));
    }
    refs->push_back((folder / ref).string());
    queries->push_back((folder / query).string());
    dx->push_back(x);
  }
  if (dx->empty()) return Status::CorruptData(path + " lists no pairs");
  return Status::Ok();
}

// The pairs to score: a pairs file, or a folder of references and one of
// queries in the same order with a displacement file.
Status ReadHeadingPairs(const HeadingArgs& args, std::vector<std::string>* refs, std::vector<std::string>* queries,
                        std::vector<double>* truth) {
  if (!args.pairs.empty()) {
    if (!args.refs.empty() || !args.queries.empty() || !args.truth.empty()) {
      return Status::InvalidArgument("--pairs lists the images and their shifts; drop --refs, --queries and --truth");
    }
    return ReadPairs(args.pairs, refs, queries, truth);
  }
  if (args.refs.empty() || args.queries.empty() || args.truth.empty()) {
    return Status::InvalidArgument("give --refs, --queries and --truth, or --pairs FILE");
  }
  Status status = ListImages(args.refs, refs);
  if (!status.ok()) return status.WithContext("--refs");
  status = ListImages(args.queries, queries);
  if (!status.ok()) return status.WithContext("--queries");
  return ReadTruth(args.truth, truth);
}

int RunHeading(HeadingArgs args) {
  if (!ParseHeadingMatching(args.matching, &args.vote.matching)) {
    return Fail("--matching must be ratio, symmetric, mutual or mutual-ratio, not '" + args.matching + "'");
  }
  if (Status checked = args.vote.Check(); !checked.ok()) return Fail(checked);
  std::vector<std::string> refs, queries;
  std::vector<double> truth;
  Status status = ReadHeadingPairs(args, &refs, &queries, &truth);
  if (!status.ok()) return Fail(status);
  std::size_t count = std::min({refs.size(), queries.size(), truth.size()});
  if (args.first > 0) count = std::min<std::size_t>(count, args.first);
  if (refs.size() != queries.size() || truth.size() < std::min(refs.size(), queries.size())) {
    std::cerr << fmt::format("note: {} refs, {} queries, {} displacements; using the first {}\n", refs.size(),
                             queries.size(), truth.size(), count);
  }

  FeatureExtractorOptions ours_options;
  ours_options.detector.hessian_threshold = args.threshold;
  ours_options.detector.max_keypoints = args.features;
  ours_options.descriptor.kernel_size = args.kernel;
  status = ours_options.Check();
  if (status.ok()) status = args.image_shift.Check();
  if (!status.ok()) return Fail(status);
  StarOptions star_options;
  star_options.max_keypoints = args.features;
  const bool star = args.detector == "star";
  // One detection and one integral image per image, then each pattern.
  auto ours = [star, &star_options, &ours_options](const std::vector<BriefPattern>& patterns) -> Extract {
    auto integral = std::make_shared<IntegralImage>();
    auto star_detector = std::make_shared<StarDetector>(star_options);
    auto fast_hessian = std::make_shared<FastHessianDetector>(ours_options.detector);
    auto briefs = std::make_shared<std::vector<BriefExtractor>>();
    for (const BriefPattern& pattern : patterns) {
      BriefOptions options = ours_options.descriptor;
      options.pattern = std::make_shared<const BriefPattern>(pattern);
      briefs->emplace_back(options);
    }
    return [star, integral, star_detector, fast_hessian, briefs](const cv::Mat& image, std::vector<Detected>* out) {
      out->clear();
      Status made = integral->Compute(image);
      if (!made.ok()) return made;
      std::vector<Keypoint> keypoints;
      made = DetectOurs(star, *star_detector, *fast_hessian, image, *integral, &keypoints);
      if (!made.ok()) return made;
      for (BriefExtractor& brief : *briefs) {
        // Every pattern drops the same border keypoints (the margin is the
        // radius plus the kernel), so the views share their points.
        FeatureSet view;
        view.keypoints = keypoints;
        DescribeStats described = brief.Compute(*integral, &view.keypoints, &view.descriptors);
        if (!described.status.ok()) return described.status;
        out->push_back(FromFeatureSet(view));
      }
      return Status::Ok();
    };
  };
  std::vector<Tally> tallies;
  tallies.push_back(Tally{
      "retrace", ours(PatternEnsemble(DefaultBriefPattern(), args.patterns, kEnsembleSeedBase)), 0, 0, {}, {}, 0});
  // The committed pattern is one draw; the same detector and voting with
  // other draws of its distribution say how much a figure owes to it. With
  // an ensemble, each draw is a whole ensemble (seeds (j-1)K+1 ... jK).
  for (int j = 1; j <= args.pattern_draws; ++j) {
    const auto base = static_cast<std::uint64_t>((j - 1) * args.patterns);
    tallies.push_back(Tally{fmt::format("draw{}", j),
                            ours(PatternEnsemble(RandomBriefPattern(base + 1), args.patterns, base + 1)),
                            0,
                            0,
                            {},
                            {},
                            0,
                            true});
  }
  if (args.peers) {
    auto opencv = [](cv::Ptr<cv::Feature2D> feature) {
      return [feature](const cv::Mat& image, std::vector<Detected>* out) {
        std::vector<cv::KeyPoint> keypoints;
        out->assign(1, Detected{});
        feature->detectAndCompute(image, cv::noArray(), keypoints, out->front().descriptors);
        for (const cv::KeyPoint& k : keypoints) out->front().points.push_back(k.pt);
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
      if (Status made = ComputeShiftCurve(ref, query, args.image_shift, &pair->image); !made.ok()) return made;
    }
    pair->a = std::make_shared<IntegralImage>();
    pair->b = std::make_shared<IntegralImage>();
    Status made = pair->a->Compute(ref);
    if (made.ok()) made = pair->b->Compute(query);
    if (made.ok()) made = DetectOurs(star, star_detector, detector, ref, *pair->a, &pair->keypoints_a);
    if (made.ok()) made = DetectOurs(star, star_detector, detector, query, *pair->b, &pair->keypoints_b);
    if (!made.ok()) return made;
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
      bool image_wrong = false;
      if (fuse_image) {
        status = args.stored_cue ? StoredCueCurve(ref, query, args.image_shift, &curve)
                                 : ComputeShiftCurve(ref, query, args.image_shift, &curve);
        if (!status.ok()) return Fail(status.WithContext(refs[i]));
        const double peak = curve.Peak();
        const double error = std::abs(peak - truth[i]);
        image_wrong = error > args.tolerance;
        image_only.wrong += image_wrong ? 1 : 0;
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
        std::vector<Detected> a, b;
        status = t.extract(ref, &a);
        if (status.ok()) status = t.extract(query, &b);
        if (!status.ok()) return Fail(status.WithContext(t.name));
        std::vector<double> votes;
        std::size_t matched = 0;
        for (std::size_t k = 0; k < a.size(); ++k) {
          const auto pairs = MatchForHeading(a[k], b[k], args.vote);
          AppendVotes(a[k], b[k], pairs, args.vote, &votes);
          matched += pairs.size();
        }
        if (fuse_image) {
          ShiftVoteOptions features_only = args.vote;
          features_only.image_weight = 0;
          const double alone = EstimateShiftFromVotes(votes, features_only);
          const bool wrong = !(std::abs(alone - truth[i]) <= args.tolerance);  // NaN: wrong
          t.features_wrong += wrong ? 1 : 0;
          t.both_cues_wrong += wrong && image_wrong ? 1 : 0;
        }
        const double estimate = EstimateShiftFromVotes(std::move(votes), args.vote, &curve);
        const double error = std::isfinite(estimate) ? std::abs(estimate - truth[i]) : 1e9;
        t.wrong += error > args.tolerance ? 1 : 0;
        if (args.per_pair) {
          std::cerr << fmt::format("{} pair {}: estimate {:.1f} px, truth {:.1f} px{}\n", t.name, i, estimate, truth[i],
                                   error > args.tolerance ? "  WRONG" : "");
        }
        t.abs_errors.push_back(error);
        t.estimates.push_back(estimate);
        t.matches += static_cast<double>(matched);
        ++t.pairs;
      }
      progress.Advance();
    }
  }

  auto rate = [](int wrong, const Tally& t) { return t.pairs ? static_cast<double>(wrong) / t.pairs : 0.0; };
  auto figures = [&](const Tally& t) {
    nlohmann::json f{{"error_rate", rate(t.wrong, t)},
                     {"pairs", t.pairs},
                     {"median_abs_error_px", Median(t.abs_errors)},
                     {"mean_matches", t.pairs ? t.matches / t.pairs : 0.0}};
    if (fuse_image && &t != &image_only) {
      f["features_only_error_rate"] = rate(t.features_wrong, t);
      f["either_cue_bound"] = rate(t.both_cues_wrong, t);
    }
    return f;
  };
  nlohmann::json out = figures(tallies[0]);
  if (fuse_image) out["image"] = figures(image_only);
  std::vector<double> draw_rates, draw_bounds;
  for (std::size_t k = 1; k < tallies.size(); ++k) {
    if (!tallies[k].pattern_draw) {
      out[tallies[k].name] = figures(tallies[k]);
    } else if (tallies[k].pairs > 0) {
      draw_rates.push_back(rate(tallies[k].wrong, tallies[k]));
      draw_bounds.push_back(rate(tallies[k].both_cues_wrong, tallies[k]));
    }
  }
  auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  };
  if (!draw_rates.empty()) {
    const auto [lowest, highest] = std::minmax_element(draw_rates.begin(), draw_rates.end());
    out["pattern_draws"] = {{"error_rates", draw_rates},
                            {"seeds", fmt::format("1-{}", draw_rates.size())},
                            {"mean", mean(draw_rates)},
                            {"min", *lowest},
                            {"max", *highest}};
    if (fuse_image) out["pattern_draws"]["either_cue_bound_mean"] = mean(draw_bounds);
  }
  if (args.grief_generations > 0) {
    GriefEvaluation grief;
    grief.options.generations = args.grief_generations;
    grief.options.tolerance = args.tolerance;
    grief.options.vote = args.vote;
    grief.options.descriptor = ours_options.descriptor;
    grief.options.seed = args.grief_seed;
    grief.patterns = args.patterns;
    grief.train_refs = args.grief_train_refs;
    grief.train_queries = args.grief_train_queries;
    grief.train_step = args.grief_train_step;
    auto make_training_pair = [&](const cv::Mat& ref, const cv::Mat& query, TrainingPair* pair) {
      return make_pair(ref, query, 0, nullptr, pair);
    };
    status = EvaluateGrief(grief, training, make_training_pair, !args.json, &out);
    if (!status.ok()) return Fail(status);
  }
  out["matching"] = HeadingMatchingName(args.vote.matching);
  out["ratio"] = args.vote.ratio;
  out["window_px"] = args.vote.window;
  out["vertical_limit_px"] = args.vote.vertical_limit;
  out["vertical_centre"] = VerticalCentreName(args.vote.vertical_centre);
  out["refine_px"] = args.vote.refine;
  out["image_weight"] = args.vote.image_weight;
  out["sky_weight"] = args.image_shift.sky_weight;
  out["orientation_weight"] = args.image_shift.orientation_weight;
  out["ncc_weight"] = args.image_shift.ncc_weight;
  out["patterns"] = args.patterns;
  out["features"] = args.features;
  out["detector"] = args.detector;
  out["tolerance_px"] = args.tolerance;
  if (args.json) {
    std::cout << out.dump() << "\n";
  } else {
    for (const Tally& t : tallies) {
      if (t.pattern_draw) continue;
      const nlohmann::json f = figures(t);
      std::cout << fmt::format(
          "{:<8} error rate {:5.1f} % over {} pairs, median |error| {:.1f} px, "
          "{:.0f} matches per pair\n",
          t.name, 100 * f["error_rate"].get<double>(), t.pairs, f["median_abs_error_px"].get<double>(),
          f["mean_matches"].get<double>());
    }
    if (fuse_image) {
      std::cout << fmt::format(
          "(feature figures above fused with the whole image at weight {}; the whole "
          "image alone: error rate {:5.1f} %; retrace's features alone {:5.1f} %; wrong "
          "for both alone, the bound of any per-pair choice of cue: {:5.1f} %)\n",
          args.vote.image_weight, 100 * out["image"]["error_rate"].get<double>(),
          100 * out["features_only_error_rate"].get<double>(), 100 * out["either_cue_bound"].get<double>());
    }
    if (out.contains("pattern_draws")) {
      const nlohmann::json& d = out["pattern_draws"];
      std::cout << fmt::format(
          "retrace with {} random BRIEF patterns: error rate mean {:.1f} %, "
          "range {:.1f}-{:.1f} %\n",
          draw_rates.size(), 100 * d["mean"].get<double>(), 100 * d["min"].get<double>(), 100 * d["max"].get<double>());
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
  CLI::App* cmd = eval.add_subcommand("heading", "Heading registration between two seasons (Krajnik et al. protocol)");
  cmd->add_option("--refs", args->refs, "Folder of reference images");
  cmd->add_option("--queries", args->queries, "Folder of query images, same order");
  cmd->add_option("--truth", args->truth, "Text file, line i = 'dx dy' of pair i");
  cmd->add_option("--pairs", args->pairs,
                  "Instead of the three above: lines 'REF QUERY dx dy', paths relative to the file");
  cmd->add_option("--features", args->features, "Features per image (all detectors)")
      ->check(Positive())
      ->capture_default_str();
  cmd->add_option("--detector", args->detector,
                  "retrace's detector: fast-hessian (SURF's, the seed paper's) or star (CenSurE, "
                  "OpenCV StarDetector's filters)")
      ->check(CLI::IsMember({"fast-hessian", "star"}))
      ->capture_default_str();
  cmd->add_option("--threshold", args->threshold, "Hessian threshold of retrace's detector")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--matching", args->matching, "ratio, symmetric, mutual or mutual-ratio")
      ->check(CLI::IsMember({"ratio", "symmetric", "mutual", "mutual-ratio"}))
      ->capture_default_str();
  cmd->add_option("--ratio", args->vote.ratio, "Nearest/second-nearest ratio")
      ->check(FiniteIn(0, 1))
      ->capture_default_str();
  cmd->add_option("--refine", args->vote.refine,
                  "Refine the histogram mode to the median of the votes within this many px (0 = the protocol's mode)")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--window", args->vote.window, "Width of the sliding histogram bin, pixels")
      ->check(Positive())
      ->capture_default_str();
  cmd->add_option("--vertical-limit", args->vote.vertical_limit,
                  "Ignore matches whose vertical displacement reaches this many pixels")
      ->check(Positive())
      ->capture_default_str();
  AddEnumOption(
      cmd, "--vertical-centre", &args->vote.vertical_centre, {VerticalCentre::kLevel, VerticalCentre::kDensest},
      VerticalCentreName,
      "Measure the vertical limit from level (0 px) or from the densest band of the matches' vertical shifts");
  cmd->add_option("--image-weight", args->vote.image_weight,
                  "Fuse a whole-image cue (the query's centre correlated with the reference at each shift) "
                  "with the feature votes at this weight (0 = features only, the protocol; 6 was best on "
                  "stromovka)")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--orientation-weight", args->image_shift.orientation_weight,
                  "Weight of the gradient-orientation (HOG cell) correlation inside the whole-image cue")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  cmd->add_option("--ncc-weight", args->image_shift.ncc_weight,
                  "Weight of the intensity template's NCC inside the whole-image cue (the cue before the "
                  "orientation term: --ncc-weight 1 --orientation-weight 0 --sky-weight 0.25)")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  cmd->add_option("--sky-weight", args->image_shift.sky_weight,
                  "Weight of the sky-profile correlation inside the whole-image cue")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  cmd->add_flag("--stored-cue", args->stored_cue,
                "Compute the whole-image cue from the reference's stored form (quantized, as a route keeps "
                "it for each keyframe) instead of from the reference image");
  cmd->add_option("--patterns", args->patterns,
                  "BRIEF patterns per image: the committed one and N - 1 random ones, each matched on its "
                  "own, their votes pooled (1 = the protocol as published)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--kernel", args->kernel, "BRIEF smoothing box side of retrace's descriptor")->capture_default_str();
  cmd->add_flag("--same-sign", args->vote.same_sign,
                "Match retrace's features only to features of the same Laplacian sign");
  cmd->add_option("--tolerance", args->tolerance, "An estimate is wrong beyond this many pixels")
      ->check(Positive())
      ->capture_default_str();
  cmd->add_flag("!--no-peers", args->peers, "Skip the ORB and SIFT figures");
  cmd->add_option("--grief-generations", args->grief_generations,
                  "Also train a GRIEF-style BRIEF pattern for this many generations and report "
                  "its 2-fold cross-validated error (0 = off)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--grief-seed", args->grief_seed, "Seed of the GRIEF search (which tests are redrawn, and how)")
      ->capture_default_str();
  auto* train_refs = cmd->add_option("--grief-train-refs", args->grief_train_refs,
                                     "Train the GRIEF pattern on these images instead and score it on --refs/"
                                     "--queries (shifts estimated, no truth needed)");
  auto* train_queries =
      cmd->add_option("--grief-train-queries", args->grief_train_queries, "Second views of --grief-train-refs");
  train_refs->needs(train_queries);
  train_queries->needs(train_refs);
  cmd->add_option("--grief-train-step", args->grief_train_step, "Use every N-th training pair")
      ->check(Positive())
      ->capture_default_str();
  cmd->add_option("--pattern-draws", args->pattern_draws,
                  "Also score retrace with this many random BRIEF patterns (seeds 1..N) drawn like the "
                  "committed one, and report their spread")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--first", args->first, "Use only the first N pairs (0 = all)");
  cmd->add_option("--report", args->report, "Folder for heading_shift.png");
  cmd->add_flag("--per-pair", args->per_pair, "Print every pair's estimate and truth on stderr");
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunHeading(*args); });
}

}  // namespace retrace::cli

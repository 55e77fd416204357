#include "apps/retrace/bench_command.h"

#include <algorithm>
#include <chrono>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/retrace/bench_support.h"
#include "apps/retrace/cli_support.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/features/integral_image.h"
#include "retrace/features/opencv_interop.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace::cli {
namespace {

constexpr const char* kDefaultImage = "/usr/share/doc/opencv-doc/examples/data/leuvenA.jpg";
constexpr const char* kDefaultPair = "/usr/share/doc/opencv-doc/examples/data/leuvenB.jpg";

struct BenchArgs {
  std::string image = kDefaultImage;
  std::string pair = kDefaultPair;
  int runs = 30;
  bool json = false;
};

// Exactly n descriptors: the strongest n, cycled if the image has fewer.
std::vector<Descriptor> FirstN(const std::vector<Descriptor>& d, std::size_t n) {
  std::vector<Descriptor> out(n);
  for (std::size_t i = 0; i < n && !d.empty(); ++i) out[i] = d[i % d.size()];
  return out;
}

struct SizeFigures {
  double detect_ms = 0;
  int keypoints = 0;
  double brief_ms_per_1000 = 0;
  double match_1000_ms = 0;
  double bfmatcher_1000_ms = 0;
  double orb1000_ms = 0;
  bool match_agrees = false;  // ours == BFMatcher on this input
};

Status Measure(const cv::Mat& image, const cv::Mat& pair, int runs, SizeFigures* f) {
  FeatureExtractorOptions options;
  FastHessianDetector detector(options.detector);
  BriefExtractor brief(options.descriptor);
  IntegralImage integral;
  if (Status s = integral.Compute(image); !s.ok()) return s;
  std::vector<Keypoint> keypoints;
  DetectionStats detection;
  f->detect_ms = MedianMs(runs, [&] {
    integral.Compute(image);
    detection = detector.Detect(integral, &keypoints);
  });
  if (!detection.status.ok()) return detection.status;
  f->keypoints = detection.keypoints;

  std::vector<Keypoint> described;
  std::vector<Descriptor> descriptors;
  const double brief_ms = MedianMs(runs, [&] {
    described = keypoints;  // BRIEF drops border points in place
    brief.Compute(integral, &described, &descriptors);
  });
  f->brief_ms_per_1000 = brief_ms * 1000.0 / static_cast<double>(std::max<std::size_t>(1, keypoints.size()));

  FeatureExtractor extractor(options);
  FeatureSet other;
  if (Status s = extractor.Extract(pair, &other).status; !s.ok()) return s;
  const auto query = FirstN(descriptors, 1000);
  const auto train = FirstN(other.descriptors, 1000);
  const HammingMatcher matcher(train);
  std::vector<BestTwoMatch> ours;
  f->match_1000_ms = MedianMs(runs, [&] { matcher.MatchBestTwo(query, &ours); });
  const cv::Mat query_mat = DescriptorsToMat(query), train_mat = DescriptorsToMat(train);
  cv::BFMatcher bf(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> theirs;
  // knnMatch appends to its output, so each run starts from an empty one.
  f->bfmatcher_1000_ms = MedianMs(runs, [&] {
    theirs.clear();
    bf.knnMatch(query_mat, train_mat, theirs, 2);
  });
  // A fast wrong answer is not a result: check ours against OpenCV's.
  f->match_agrees = theirs.size() == ours.size();
  for (std::size_t q = 0; f->match_agrees && q < ours.size(); ++q) {
    f->match_agrees = theirs[q].size() == 2 && ours[q].best_train == theirs[q][0].trainIdx &&
                      ours[q].best_distance == static_cast<int>(theirs[q][0].distance) &&
                      ours[q].second_distance == static_cast<int>(theirs[q][1].distance);
  }

  cv::Ptr<cv::ORB> orb = cv::ORB::create(1000);
  std::vector<cv::KeyPoint> orb_keypoints;
  cv::Mat orb_descriptors;
  f->orb1000_ms = MedianMs(runs, [&] { orb->detectAndCompute(image, cv::noArray(), orb_keypoints, orb_descriptors); });
  return Status::Ok();
}

int RunBench(const BenchArgs& args) {
  cv::Mat image, pair;
  if (Status s = ReadImage(args.image, &image); !s.ok())
    return Fail(s.message() + " (install opencv-doc, or pass --image)");
  if (Status s = ReadImage(args.pair, &pair); !s.ok())
    return Fail(s.message() + " (install opencv-doc, or pass --pair)");
  if (args.runs < 1) return Fail("--runs must be at least 1");
  cv::setNumThreads(1);  // single thread, ours and OpenCV's alike
  struct Size {
    const char* suffix;
    cv::Size size;
  };
  const Size sizes[] = {{"", {640, 480}}, {"_5mp", {2592, 1936}}};
  nlohmann::json out;
  out["image"] = args.image;
  out["runs"] = args.runs;
  out["simd_target"] = MatcherSimdTarget();
  std::string table = fmt::format("retrace bench features: {} (median of {} runs, 1 thread, SIMD {})\n", args.image,
                                  args.runs, MatcherSimdTarget());
  table += fmt::format("{:>10} {:>10} {:>6} {:>12} {:>10} {:>12} {:>8} {:>10} {:>6}\n", "size", "detect_ms", "kp",
                       "brief/1000", "match_ms", "bfmatch_ms", "ratio", "orb1000_ms", "valid");
  bool all_valid = true;
  for (const Size& s : sizes) {
    cv::Mat scaled, scaled_pair;
    cv::resize(image, scaled, s.size, 0, 0, s.size.width < image.cols ? cv::INTER_AREA : cv::INTER_LINEAR);
    cv::resize(pair, scaled_pair, s.size, 0, 0, s.size.width < pair.cols ? cv::INTER_AREA : cv::INTER_LINEAR);
    SizeFigures f;
    if (Status st = Measure(scaled, scaled_pair, args.runs, &f); !st.ok()) return Fail(st);
    const std::string k(s.suffix);
    out["detect_ms" + k] = f.detect_ms;
    out["keypoints" + k] = f.keypoints;
    out["brief_ms_per_1000" + k] = f.brief_ms_per_1000;
    out["match_1000_ms" + k] = f.match_1000_ms;
    out["bfmatcher_1000_ms" + k] = f.bfmatcher_1000_ms;
    out["orb1000_ms" + k] = f.orb1000_ms;
    out["match_speedup" + k] = f.bfmatcher_1000_ms / f.match_1000_ms;
    out["match_valid" + k] = f.match_agrees;
    all_valid = all_valid && f.match_agrees;
    table += fmt::format("{:>10} {:>10.3f} {:>6} {:>12.3f} {:>10.3f} {:>12.3f} {:>7.1f}x {:>10.3f} {:>6}\n",
                         fmt::format("{}x{}", s.size.width, s.size.height), f.detect_ms, f.keypoints,
                         f.brief_ms_per_1000, f.match_1000_ms, f.bfmatcher_1000_ms,
                         f.bfmatcher_1000_ms / f.match_1000_ms, f.orb1000_ms, f.match_agrees ? "yes" : "NO");
  }
  if (args.json) {
    std::cout << out.dump() << "\n";
  } else {
    std::cout
        << table
        << "ratio = cv::BFMatcher(NORM_HAMMING) knnMatch k=2 time / retrace best-two time, same 1000x1000 input\n";
  }
  return all_valid ? kExitOk : Fail("matcher results differ from cv::BFMatcher");
}

}  // namespace

void AddBenchCommand(CLI::App& app, int* exit_code) {
  CLI::App* bench = app.add_subcommand("bench", "Measure speed against OpenCV on the same input");
  bench->require_subcommand(1);
  auto args = std::make_shared<BenchArgs>();
  CLI::App* features = bench->add_subcommand("features", "Fast-Hessian, BRIEF-32 and matching vs ORB and BFMatcher");
  features->add_option("--image", args->image, "Image to measure on (resized to 640x480 and 2592x1936)")
      ->capture_default_str();
  features->add_option("--pair", args->pair, "Second image, the train set of the matching figures")
      ->capture_default_str();
  features->add_option("--runs", args->runs, "Timed runs per figure (median)")->capture_default_str();
  features->add_flag("--json", args->json, "Print one JSON object with the figures");
  features->callback([args, exit_code] { *exit_code = RunBench(*args); });
  AddBenchLocalizeCommand(*bench, exit_code);
  AddBenchRepeatCommand(*bench, exit_code);
}

}  // namespace retrace::cli

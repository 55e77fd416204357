#include "apps/retrace/features_command.h"

#include <fstream>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/retrace/cli_support.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/features/star_detector.h"

namespace retrace::cli {
namespace {

struct FeaturesArgs {
  std::string image;
  std::string draw;
  std::string out;
  std::string detector = "fast-hessian";  // or "star"
  double threshold = FastHessianOptions{}.hessian_threshold;
  int max_keypoints = 0;
  bool oriented = false;
  bool json = false;
};

std::string Hex(const Descriptor& d) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex(2 * d.size(), '0');
  for (std::size_t i = 0; i < d.size(); ++i) {
    hex[2 * i] = kDigits[d[i] >> 4];
    hex[2 * i + 1] = kDigits[d[i] & 15];
  }
  return hex;
}

Status DrawKeypoints(const cv::Mat& gray, const FeatureSet& features, const std::string& path) {
  cv::Mat canvas;
  cv::cvtColor(gray, canvas, cv::COLOR_GRAY2BGR);
  // Circles of the keypoint's size (the box-filter side): blue for bright
  // blobs (Laplacian -1), orange for dark ones.
  for (std::size_t i = 0; i < features.size(); ++i) {
    const Keypoint& k = features.keypoints[i];
    const cv::Scalar colour = k.laplacian < 0 ? cv::Scalar(255, 160, 0) : cv::Scalar(0, 140, 255);
    cv::circle(canvas, cv::Point2f(k.x, k.y), std::max(1, static_cast<int>(k.size / 2)), colour, 1, cv::LINE_AA);
    if (k.angle >= 0) {
      const float a = k.angle * static_cast<float>(CV_PI / 180.0);
      cv::line(canvas, cv::Point2f(k.x, k.y),
               cv::Point2f(k.x + std::cos(a) * k.size / 2, k.y + std::sin(a) * k.size / 2), colour, 1, cv::LINE_AA);
    }
  }
  const std::string label = fmt::format("{} keypoints", features.size());
  cv::putText(canvas, label, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(canvas, label, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  try {
    if (!cv::imwrite(path, canvas)) return Status::IoError("could not write " + path);
  } catch (const cv::Exception& e) {
    return Status::IoError("could not write " + path + ": " + e.what());
  }
  return Status::Ok();
}

// What one extraction did, whichever detector ran.
struct Extraction {
  Status status;
  int detected = 0;
  int described = 0;
  int dropped_border = 0;
  double integral_ms = 0;  // Fast-Hessian only: STAR builds its tables inside detection
  double detect_ms = 0;
  double brief_ms = 0;
  double total_ms = 0;
};

Extraction Extract(const FeaturesArgs& args, const cv::Mat& image, FeatureSet* features) {
  Extraction out;
  if (args.detector == "star") {
    if (args.oriented) {
      out.status = Status::InvalidArgument("--oriented needs --detector fast-hessian: STAR keypoints are upright");
      return out;
    }
    StarOptions star;
    star.max_keypoints = args.max_keypoints;
    StarDetector detector(star);
    const StarDetectionStats detection = detector.Detect(image, &features->keypoints);
    if (!detection.status.ok()) {
      out.status = detection.status;
      return out;
    }
    BriefExtractor brief;
    const DescribeStats description = brief.Compute(image, &features->keypoints, &features->descriptors);
    out.status = description.status;
    out.detected = detection.keypoints;
    out.described = description.described;
    out.dropped_border = description.dropped_border;
    out.detect_ms = detection.milliseconds;
    out.brief_ms = description.milliseconds;
    out.total_ms = out.detect_ms + out.brief_ms;
    return out;
  }
  FeatureExtractorOptions options;
  options.detector.hessian_threshold = args.threshold;
  options.detector.max_keypoints = args.max_keypoints;
  options.detector.upright = !args.oriented;
  options.descriptor.steered = args.oriented;
  FeatureExtractor extractor(options);
  const ExtractionStats stats = extractor.Extract(image, features);
  out.status = stats.status;
  out.detected = stats.detection.keypoints;
  out.described = stats.description.described;
  out.dropped_border = stats.description.dropped_border;
  out.integral_ms = stats.integral_milliseconds;
  out.detect_ms = stats.detection.milliseconds;
  out.brief_ms = stats.description.milliseconds;
  out.total_ms = stats.total_milliseconds;
  return out;
}

int RunFeatures(const FeaturesArgs& args) {
  cv::Mat image;
  if (Status status = ReadImage(args.image, &image); !status.ok()) return Fail(status);
  FeatureSet features;
  const Extraction stats = Extract(args, image, &features);
  if (!stats.status.ok()) return Fail(stats.status.message() + " (" + args.image + ")");

  if (!args.draw.empty()) {
    if (Status status = DrawKeypoints(image, features, args.draw); !status.ok()) return Fail(status);
  }
  if (!args.out.empty()) {
    nlohmann::json doc;
    doc["image"] = args.image;
    doc["width"] = image.cols;
    doc["height"] = image.rows;
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t i = 0; i < features.size(); ++i) {
      const Keypoint& k = features.keypoints[i];
      list.push_back({{"x", k.x},
                      {"y", k.y},
                      {"size", k.size},
                      {"response", k.response},
                      {"octave", k.octave},
                      {"laplacian", k.laplacian},
                      {"angle", k.angle},
                      {"descriptor", Hex(features.descriptors[i])}});
    }
    doc["keypoints"] = std::move(list);
    std::ofstream file(args.out);
    file << doc.dump(1) << "\n";
    if (!file) return Fail("could not write " + args.out);
  }
  if (args.json) {
    nlohmann::json out = {{"image", args.image},
                          {"width", image.cols},
                          {"height", image.rows},
                          {"keypoints", features.size()},
                          {"detector", args.detector},
                          {"detected", stats.detected},
                          {"dropped_border", stats.dropped_border},
                          {"integral_ms", stats.integral_ms},
                          {"detect_ms", stats.detect_ms},
                          {"brief_ms", stats.brief_ms},
                          {"total_ms", stats.total_ms}};
    std::cout << out.dump() << "\n";
  } else {
    const std::string detector =
        args.detector == "star" ? std::string("STAR") : fmt::format("Fast-Hessian, threshold {}", args.threshold);
    std::cout << fmt::format(
        "{}: {}x{}\n  detected  {:6d} keypoints in {:7.3f} ms ({})\n"
        "  described {:6d} keypoints in {:7.3f} ms (BRIEF-32; {} too close to the border)\n"
        "  total {:.3f} ms{}\n",
        args.image, image.cols, image.rows, stats.detected, stats.detect_ms, detector, stats.described, stats.brief_ms,
        stats.dropped_border, stats.total_ms,
        args.detector == "star" ? std::string()
                                : fmt::format(" including the integral image ({:.3f} ms)", stats.integral_ms));
    if (!args.draw.empty()) std::cout << "  drew keypoints to " << args.draw << "\n";
    if (!args.out.empty()) std::cout << "  wrote keypoints and descriptors to " << args.out << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddFeaturesCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<FeaturesArgs>();
  CLI::App* cmd = app.add_subcommand("features", "Detect Fast-Hessian keypoints and BRIEF-32 descriptors in one image");
  cmd->add_option("image", args->image, "Image file (any format OpenCV reads)")->required();
  cmd->add_option("--draw", args->draw, "Write a PNG with the keypoints drawn at their size");
  cmd->add_option("--out", args->out, "Write every keypoint and its descriptor (64 hex digits) as JSON");
  cmd->add_option("--detector", args->detector, "fast-hessian (SURF's, the paper's) or star (CenSurE)")
      ->check(CLI::IsMember({"fast-hessian", "star"}))
      ->capture_default_str();
  cmd->add_option("--threshold", args->threshold, "Hessian threshold (paper: 200; Fast-Hessian only)")
      ->capture_default_str();
  cmd->add_option("--max-keypoints", args->max_keypoints, "Keep the strongest N keypoints (0 = all)")
      ->capture_default_str();
  cmd->add_flag("--oriented", args->oriented, "Assign SURF orientations and steer BRIEF (default: upright)");
  cmd->add_flag("--json", args->json, "Print one JSON object with the counts and timings");
  cmd->callback([args, exit_code] { *exit_code = RunFeatures(*args); });
}

}  // namespace retrace::cli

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

namespace retrace::cli {
namespace {

struct FeaturesArgs {
  std::string image;
  std::string draw;
  std::string out;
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

int RunFeatures(const FeaturesArgs& args) {
  cv::Mat image;
  if (Status status = ReadImage(args.image, &image); !status.ok()) return Fail(status);
  FeatureExtractorOptions options;
  options.detector.hessian_threshold = args.threshold;
  options.detector.max_keypoints = args.max_keypoints;
  options.detector.upright = !args.oriented;
  options.descriptor.steered = args.oriented;
  FeatureExtractor extractor(options);
  FeatureSet features;
  const ExtractionStats stats = extractor.Extract(image, &features);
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
      list.push_back({{"x", k.x}, {"y", k.y}, {"size", k.size}, {"response", k.response},
                      {"octave", k.octave}, {"laplacian", k.laplacian}, {"angle", k.angle},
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
                          {"detected", stats.detection.keypoints},
                          {"dropped_border", stats.description.dropped_border},
                          {"integral_ms", stats.integral_milliseconds},
                          {"detect_ms", stats.detection.milliseconds},
                          {"brief_ms", stats.description.milliseconds},
                          {"total_ms", stats.total_milliseconds}};
    std::cout << out.dump() << "\n";
  } else {
    std::cout << fmt::format(
        "{}: {}x{}\n  detected  {:6d} keypoints in {:7.3f} ms (Fast-Hessian, threshold {})\n"
        "  described {:6d} keypoints in {:7.3f} ms (BRIEF-32; {} too close to the border)\n"
        "  total {:.3f} ms including the integral image ({:.3f} ms)\n",
        args.image, image.cols, image.rows, stats.detection.keypoints, stats.detection.milliseconds,
        args.threshold, stats.description.described, stats.description.milliseconds,
        stats.description.dropped_border, stats.total_milliseconds, stats.integral_milliseconds);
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
  cmd->add_option("--threshold", args->threshold, "Hessian threshold (paper: 200)")->capture_default_str();
  cmd->add_option("--max-keypoints", args->max_keypoints, "Keep the strongest N keypoints (0 = all)")
      ->capture_default_str();
  cmd->add_flag("--oriented", args->oriented, "Assign SURF orientations and steer BRIEF (default: upright)");
  cmd->add_flag("--json", args->json, "Print one JSON object with the counts and timings");
  cmd->callback([args, exit_code] { *exit_code = RunFeatures(*args); });
}

}  // namespace retrace::cli

#include "src/testing/test_data.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/features/fast_hessian.h"

namespace retrace::testing {

cv::Mat BlurredNoise(int width, int height, int seed, double sigma) {
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  cv::Mat noise(height, width, CV_8UC1);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat blurred;
  cv::GaussianBlur(noise, blurred, cv::Size(0, 0), sigma);
  cv::normalize(blurred, blurred, 0, 255, cv::NORM_MINMAX);
  return blurred;
}

std::optional<std::string> OpenCvSampleDir() {
  if (const char* env = std::getenv("RETRACE_OPENCV_SAMPLES"); env != nullptr && *env != '\0') {
    return std::string(env);
  }
  const std::string debian = "/usr/share/doc/opencv-doc/examples/data";
  if (std::filesystem::is_directory(debian)) return debian;
  return std::nullopt;
}

cv::Mat LoadOpenCvSample(const std::string& name) {
  const auto dir = OpenCvSampleDir();
  if (!dir) return {};
  return cv::imread(*dir + "/" + name, cv::IMREAD_GRAYSCALE);
}

std::string MissingSampleMessage(const std::string& name) {
  return "OpenCV sample image '" + name +
         "' not found: install Debian's opencv-doc package (scripts/setup.sh does) or set "
         "RETRACE_OPENCV_SAMPLES";
}

QuarterTurnPairs PairThroughQuarterTurn(const cv::Mat& image, int max_keypoints) {
  QuarterTurnPairs out;
  cv::rotate(image, out.rotated, cv::ROTATE_90_CLOCKWISE);
  FastHessianOptions options;
  options.upright = false;
  options.max_keypoints = max_keypoints;
  FastHessianDetector detector(options);
  if (!detector.Detect(image, &out.a).status.ok() || !detector.Detect(out.rotated, &out.b).status.ok()) return out;
  for (std::size_t i = 0; i < out.a.size(); ++i) {
    const Keypoint& k = out.a[i];
    const float rx = static_cast<float>(image.rows - 1) - k.y, ry = k.x;
    for (std::size_t j = 0; j < out.b.size(); ++j) {
      const Keypoint& m = out.b[j];
      if (std::hypot(m.x - rx, m.y - ry) < 1.0f && std::abs(m.size - k.size) <= 2.0f) {
        out.pairs.emplace_back(i, j);
        break;
      }
    }
  }
  return out;
}

}  // namespace retrace::testing

#pragma once

// Where tests find real images. Nothing here is copied into the repository:
// Debian's opencv-doc ships the standard test images, and ../shared/data
// holds the route data sets. Tests that need a missing file skip with a
// message saying what to install.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/features/keypoint.h"

namespace retrace::testing {

// Folder of Debian's opencv-doc sample images, or nullopt when not installed.
std::optional<std::string> OpenCvSampleDir();

// Reads an opencv-doc sample image in grey; empty Mat when absent.
cv::Mat LoadOpenCvSample(const std::string& name);

// Message for GTEST_SKIP when an opencv-doc sample is missing.
std::string MissingSampleMessage(const std::string& name);

// Uniform noise blurred by a Gaussian of `sigma` px and stretched to
// 0-255: texture at every scale above sigma, the same for the same seed.
cv::Mat BlurredNoise(int width, int height, int seed, double sigma);

// Keypoints of `image` and of its quarter turn clockwise that are the same
// scene point: (x, y) maps to (rows - 1 - y, x), size within 2 px. Returns
// (index in a, index in b) pairs. The quarter turn is exact (no resampling),
// so it isolates what rotation does to orientations and descriptors.
struct QuarterTurnPairs {
  std::vector<Keypoint> a, b;  // oriented keypoints of the image and of the turn
  cv::Mat rotated;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
};
QuarterTurnPairs PairThroughQuarterTurn(const cv::Mat& image, int max_keypoints);

}  // namespace retrace::testing

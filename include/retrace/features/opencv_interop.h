#pragma once

// Conversions to OpenCV's types, for drawing, for cv::evaluateFeatureDetector
// and for comparing against cv::BFMatcher.

#include <span>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "retrace/features/keypoint.h"

namespace retrace {

// cv::KeyPoint with the Laplacian sign in class_id.
std::vector<cv::KeyPoint> ToCvKeyPoints(std::span<const Keypoint> keypoints);

// An N x 32 CV_8UC1 matrix, one descriptor per row (cv::BFMatcher's input).
cv::Mat DescriptorsToMat(std::span<const Descriptor> descriptors);

}  // namespace retrace

#pragma once

// Where tests find real images. Nothing here is copied into the repository:
// Debian's opencv-doc ships the standard test images, and ../shared/data
// holds the route data sets. Tests that need a missing file skip with a
// message saying what to install.

#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

namespace retrace::testing {

// Folder of Debian's opencv-doc sample images, or nullopt when not installed.
std::optional<std::string> OpenCvSampleDir();

// Reads an opencv-doc sample image in grey; empty Mat when absent.
cv::Mat LoadOpenCvSample(const std::string& name);

// Message for GTEST_SKIP when an opencv-doc sample is missing.
std::string MissingSampleMessage(const std::string& name);

}  // namespace retrace::testing

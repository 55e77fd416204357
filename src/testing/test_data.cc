#include "src/testing/test_data.h"

#include <cstdlib>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

namespace retrace::testing {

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

}  // namespace retrace::testing

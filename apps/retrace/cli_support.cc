#include "apps/retrace/cli_support.h"

#include <filesystem>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

namespace retrace::cli {

int Fail(const std::string& message) {
  std::cerr << "retrace: " << message << "\n";
  return kExitFailure;
}

int Fail(const Status& status) { return Fail(status.message()); }

Status ReadImage(const std::string& path, cv::Mat* image) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return Status::NotFound("no such file: " + path);
  if (std::filesystem::is_directory(path, error)) return Status::InvalidArgument(path + " is a directory, not an image");
  *image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (image->empty()) {
    return Status::CorruptData(path + " is not an image OpenCV can decode (corrupt, truncated, or another format)");
  }
  return Status::Ok();
}

}  // namespace retrace::cli

#include "retrace/core/image.h"

#include <string>

#include <opencv2/imgproc.hpp>

namespace retrace {

Status CheckImage8U(const cv::Mat& image, int min_width, int min_height, std::string_view what) {
  const std::string name(what);
  if (image.empty()) return Status::InvalidArgument(name + " is empty");
  if (image.dims != 2) {
    return Status::InvalidArgument(name + " has " + std::to_string(image.dims) + " dimensions; expected a 2-D image");
  }
  if (image.depth() != CV_8U) {
    static constexpr const char* kDepthNames[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
    return Status::InvalidArgument(name + " has depth " + kDepthNames[image.depth() & 7] +
                                   "; expected 8 bits per channel (CV_8U)");
  }
  const int channels = image.channels();
  if (channels != 1 && channels != 3 && channels != 4) {
    return Status::InvalidArgument(name + " has " + std::to_string(channels) +
                                   " channels; expected 1 (grey), 3 (BGR) or 4 (BGRA)");
  }
  if (image.cols < min_width || image.rows < min_height) {
    return Status::InvalidArgument(name + " is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                   " pixels; at least " + std::to_string(min_width) + "x" + std::to_string(min_height) +
                                   " is needed");
  }
  return Status::Ok();
}

const cv::Mat& AsGray8(const cv::Mat& image, cv::Mat* buffer) {
  switch (image.channels()) {
    case 1: return image;
    case 3: cv::cvtColor(image, *buffer, cv::COLOR_BGR2GRAY); return *buffer;
    default: cv::cvtColor(image, *buffer, cv::COLOR_BGRA2GRAY); return *buffer;
  }
}

double GroundIntensity(const cv::Mat& image) {
  if (image.rows < 2) return cv::mean(image)[0];
  return cv::mean(image.rowRange(image.rows / 2, image.rows))[0];
}

}  // namespace retrace

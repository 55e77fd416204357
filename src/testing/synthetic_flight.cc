#include "src/testing/synthetic_flight.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace retrace::testing {

cv::Mat FlightFrame(const cv::Mat& scene, int i, cv::Size size, double zoom_step, double dx, double dy) {
  const double zoom = 1.0 + zoom_step * i;
  // Keep the output's aspect ratio inside the scene.
  const double base_width = std::min<double>(scene.cols, scene.rows * size.width / static_cast<double>(size.height));
  const double width = base_width / zoom;
  const double height = width * size.height / size.width;
  const double cx = scene.cols / 2.0 + dx, cy = scene.rows / 2.0 + dy;
  const cv::Matx23d crop_to_frame(size.width / width, 0, -(cx - width / 2) * size.width / width, 0,
                                  size.height / height, -(cy - height / 2) * size.height / height);
  cv::Mat frame;
  cv::warpAffine(scene, frame, crop_to_frame, size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return frame;
}

}  // namespace retrace::testing

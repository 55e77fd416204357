#include "retrace/localization/difference_rate.h"

#include <string>

#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"

namespace retrace {

Status DifferenceRateOptions::Check() const {
  if (thumbnail_width < 8 || thumbnail_height < 8) {
    return Status::InvalidArgument("difference-rate thumbnails must be at least 8x8, got " +
                                   std::to_string(thumbnail_width) + "x" + std::to_string(thumbnail_height));
  }
  return Status::Ok();
}

Status MakeDifferenceThumbnail(const cv::Mat& image, const DifferenceRateOptions& options, cv::Mat* thumbnail) {
  thumbnail->release();
  Status status = options.Check();
  if (!status.ok()) return status;
  status = CheckImage8U(image, 1, 1, "difference-rate image");
  if (!status.ok()) return status;
  cv::Mat buffer;
  const cv::Mat& grey = AsGray8(image, &buffer);
  cv::Mat small;
  cv::resize(grey, small, cv::Size(options.thumbnail_width, options.thumbnail_height), 0, 0, cv::INTER_AREA);
  small.convertTo(*thumbnail, CV_32F);
  return Status::Ok();
}

double DifferenceRate(const cv::Mat& reference, const cv::Mat& current, Status* status) {
  auto fail = [&](std::string message) {
    if (status) *status = Status::InvalidArgument("difference rate: " + std::move(message));
    return -1.0;
  };
  if (reference.empty() || current.empty()) return fail("a thumbnail is empty");
  if (reference.size() != current.size()) {
    return fail("thumbnails differ in size (" + std::to_string(reference.cols) + "x" + std::to_string(reference.rows) +
                " vs " + std::to_string(current.cols) + "x" + std::to_string(current.rows) + ")");
  }
  if (reference.type() != CV_32FC1 || current.type() != CV_32FC1) {
    return fail("thumbnails must be single-channel float (MakeDifferenceThumbnail)");
  }
  cv::Mat d;
  cv::matchTemplate(current, reference, d, cv::TM_CCORR_NORMED);
  if (status) *status = Status::Ok();
  return static_cast<double>(d.at<float>(0, 0));
}

}  // namespace retrace

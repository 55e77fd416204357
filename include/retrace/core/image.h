#pragma once

#include <string_view>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

// Checks that `image` is something the feature engine can read: non-empty,
// 8 bits per channel, 1, 3 or 4 channels (grey, BGR, BGRA), and at least
// min_width x min_height pixels. `what` names the image in the message.
Status CheckImage8U(const cv::Mat& image, int min_width, int min_height,
                    std::string_view what = "image");

// Returns a single-channel 8-bit view of `image`: the image itself when it is
// already grey, otherwise a conversion written into *buffer (whose memory is
// reused from call to call, so a warm buffer costs no allocation).
// `image` must have passed CheckImage8U.
const cv::Mat& AsGray8(const cv::Mat& image, cv::Mat* buffer);

}  // namespace retrace

#pragma once

#include <cstdint>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace {

// The most pixels retrace decodes or accepts in one image: 50 MP, above an
// 8K frame (33 MP) and any drone camera's stills, far below an image bomb
// (a 60000 x 60000 header is 3.6 GP). Decoders check a declared size
// against it before they allocate.
inline constexpr std::int64_t kMaxImagePixels = 50'000'000;

// Checks that `image` is something the feature engine can read: non-empty,
// 8 bits per channel, 1, 3 or 4 channels (grey, BGR, BGRA), and at least
// min_width x min_height pixels. `what` names the image in the message.
Status CheckImage8U(const cv::Mat& image, int min_width, int min_height, std::string_view what = "image");

// Returns a single-channel 8-bit view of `image`: the image itself when it is
// already grey, otherwise a conversion written into *buffer (whose memory is
// reused from call to call, so a warm buffer costs no allocation).
// `image` must have passed CheckImage8U.
const cv::Mat& AsGray8(const cv::Mat& image, cv::Mat* buffer);

// The mean grey level of the lower half of `image` (8-bit grey), where a
// forward camera sees the ground rather than the sky: the brightness a
// route stores per keyframe (KeyframeRecord::ground_intensity) and a repeat
// brings its frames to (ExposureRegion::kGround). The whole image's mean
// for an image of one row.
double GroundIntensity(const cv::Mat& image);

}  // namespace retrace

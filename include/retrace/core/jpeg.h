#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>
#if __cplusplus >= 202002L
#include <span>
#endif

#include <opencv2/core/mat.hpp>

#include "retrace/core/image.h"
#include "retrace/core/status.h"

namespace retrace {

// JPEG in memory, for keyframe thumbnails and frames on disk.
//
// Through libjpeg-turbo's TurboJPEG API, not OpenCV's imgcodecs: Debian's
// imgcodecs links GDAL, GDCM, OpenEXR, poppler and about 120 other
// libraries, and loading them costs every process ~50 MB resident before
// it decodes a single image. The on-board library's only image I/O is the
// thumbnail, so it takes the codec alone (docs/teach_repeat.md, memory).

// Encodes an 8-bit grey, BGR or BGRA image at `quality` (1-100).
Status EncodeJpeg(const cv::Mat& image, int quality, std::vector<std::uint8_t>* jpeg);

// Decodes a JPEG to 8-bit grey (`grey`) or BGR. A truncated or corrupt
// stream is an error, never a partial image; so is a header declaring more
// than max_pixels, refused before anything is allocated. Pointer and size
// so that the ROS adapter (C++17) decodes its frames with it too.
Status DecodeJpeg(const std::uint8_t* jpeg, std::size_t size, cv::Mat* image, bool grey = true,
                  std::int64_t max_pixels = kMaxImagePixels);

#if __cplusplus >= 202002L
inline Status DecodeJpeg(std::span<const std::uint8_t> jpeg, cv::Mat* image, bool grey = true,
                         std::int64_t max_pixels = kMaxImagePixels) {
  return DecodeJpeg(jpeg.data(), jpeg.size(), image, grey, max_pixels);
}

// The width and height a JPEG's header declares, without decoding.
Status ReadJpegSize(std::span<const std::uint8_t> jpeg, int* width, int* height);
#endif

}  // namespace retrace

#pragma once

// The size an image file declares, read from its header before anything
// is decoded: a 75 KB JPEG or an 875 KB PNG can declare 30000 x 30000
// pixels, and a decoder allocates what the header says. Every path that
// decodes an image a user or a sensor supplied (files, compressed camera
// messages, route thumbnails) checks the declared size against a pixel
// limit first (kMaxImagePixels by default, core/image.h).

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "retrace/core/status.h"

namespace retrace {

// The formats retrace reads from files (the image folders' extensions).
enum class ImageFormat { kJpeg, kPng, kBmp, kPnm, kTiff };
const char* ImageFormatName(ImageFormat format);

struct ImageHeader {
  ImageFormat format = ImageFormat::kJpeg;
  std::int64_t width = 0;
  std::int64_t height = 0;
};

// The format (from the file's signature, not its name) and the declared
// width and height. CorruptData when the signature is none of these or the
// header is cut short or declares no size; InvalidArgument for a variant
// retrace does not read (BigTIFF, PAM). Pointer and size rather than a
// span, so that the ROS adapter (C++17) can check its messages.
Status ReadImageHeader(const std::uint8_t* bytes, std::size_t size, ImageHeader* header);

// InvalidArgument, naming `what`, when width x height exceeds max_pixels.
Status CheckImagePixels(std::int64_t width, std::int64_t height, std::int64_t max_pixels, std::string_view what);

}  // namespace retrace

#include "retrace/core/jpeg.h"

#include <turbojpeg.h>

#include <memory>
#include <string>

#include "retrace/core/image.h"
#include "retrace/core/image_header.h"

namespace retrace {
namespace {

struct HandleCloser {
  void operator()(void* handle) const { tjDestroy(handle); }
};
using Handle = std::unique_ptr<void, HandleCloser>;

std::string Why(void* handle) { return tjGetErrorStr2(handle); }

}  // namespace

Status EncodeJpeg(const cv::Mat& image, int quality, std::vector<std::uint8_t>* jpeg) {
  jpeg->clear();
  Status status = CheckImage8U(image, 1, 1, "JPEG input");
  if (!status.ok()) return status;
  if (quality < 1 || quality > 100) {
    return Status::InvalidArgument("JPEG quality must be in 1-100, got " + std::to_string(quality));
  }
  const cv::Mat pixels = image.isContinuous() ? image : image.clone();
  int format = TJPF_GRAY;
  int subsampling = TJSAMP_GRAY;
  if (pixels.channels() == 3) format = TJPF_BGR, subsampling = TJSAMP_420;
  if (pixels.channels() == 4) format = TJPF_BGRA, subsampling = TJSAMP_420;
  Handle handle(tjInitCompress());
  if (!handle) return Status::Internal("JPEG: cannot start the encoder: " + Why(nullptr));
  unsigned char* out = nullptr;
  unsigned long size = 0;
  if (tjCompress2(handle.get(), pixels.data, pixels.cols, 0, pixels.rows, format, &out, &size, subsampling, quality,
                  TJFLAG_ACCURATEDCT) != 0) {
    const std::string why = Why(handle.get());
    tjFree(out);
    return Status::Internal("JPEG: cannot encode a " + std::to_string(pixels.cols) + "x" + std::to_string(pixels.rows) +
                            " image: " + why);
  }
  jpeg->assign(out, out + size);
  tjFree(out);
  return Status::Ok();
}

namespace {

Status HeaderSize(void* handle, std::span<const std::uint8_t> jpeg, int* width, int* height) {
  *width = *height = 0;
  if (jpeg.empty()) return Status::InvalidArgument("JPEG: no data");
  int subsampling = 0, colorspace = 0;
  // TurboJPEG takes a non-const pointer but only reads it.
  auto* data = const_cast<unsigned char*>(jpeg.data());
  if (tjDecompressHeader3(handle, data, static_cast<unsigned long>(jpeg.size()), width, height, &subsampling,
                          &colorspace) != 0) {
    return Status::CorruptData("JPEG: not a JPEG stream (" + Why(handle) + ")");
  }
  if (*width <= 0 || *height <= 0) return Status::CorruptData("JPEG: the header gives no image size");
  return Status::Ok();
}

}  // namespace

Status ReadJpegSize(std::span<const std::uint8_t> jpeg, int* width, int* height) {
  Handle handle(tjInitDecompress());
  if (!handle) return Status::Internal("JPEG: cannot start the decoder: " + Why(nullptr));
  return HeaderSize(handle.get(), jpeg, width, height);
}

Status DecodeJpeg(const std::uint8_t* bytes, std::size_t byte_count, cv::Mat* image, bool grey,
                  std::int64_t max_pixels) {
  *image = cv::Mat();
  const std::span<const std::uint8_t> jpeg(bytes, byte_count);
  Handle handle(tjInitDecompress());
  if (!handle) return Status::Internal("JPEG: cannot start the decoder: " + Why(nullptr));
  int width = 0, height = 0;
  Status status = HeaderSize(handle.get(), jpeg, &width, &height);
  if (!status.ok()) return status;
  status = CheckImagePixels(width, height, max_pixels, "JPEG: the header");
  if (!status.ok()) return status;
  auto* data = const_cast<unsigned char*>(jpeg.data());
  const auto size = static_cast<unsigned long>(jpeg.size());
  cv::Mat out(height, width, grey ? CV_8UC1 : CV_8UC3);
  if (tjDecompress2(handle.get(), data, size, out.data, width, 0, height, grey ? TJPF_GRAY : TJPF_BGR,
                    TJFLAG_ACCURATEDCT) != 0) {
    // libjpeg-turbo pads a truncated stream with grey and calls it a
    // warning; a thumbnail or frame that is not all there is refused.
    return Status::CorruptData("JPEG: corrupt or truncated data (" + Why(handle.get()) + ")");
  }
  *image = std::move(out);
  return Status::Ok();
}

}  // namespace retrace

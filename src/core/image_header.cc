#include "retrace/core/image_header.h"

#include <array>
#include <cctype>
#include <cstring>
#include <span>
#include <string>

#include "retrace/core/jpeg.h"

namespace retrace {
namespace {

// Reads fixed-width integers at an offset without passing the end.
class Bytes {
 public:
  explicit Bytes(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  std::size_t size() const { return bytes_.size(); }
  bool Has(std::size_t offset, std::size_t count) const {
    return offset <= bytes_.size() && count <= bytes_.size() - offset;
  }
  std::uint8_t At(std::size_t offset) const { return bytes_[offset]; }
  // Little- or big-endian unsigned integer of `count` bytes (<= 4).
  std::uint32_t Read(std::size_t offset, std::size_t count, bool big_endian) const {
    std::uint32_t value = 0;
    for (std::size_t i = 0; i < count; ++i) {
      const std::uint32_t byte = bytes_[offset + (big_endian ? i : count - 1 - i)];
      value = (value << 8) | byte;
    }
    return value;
  }
  // A literal's bytes, NULs included (string_view would stop at one).
  template <std::size_t N>
  bool StartsWith(const char (&signature)[N]) const {
    return bytes_.size() >= N - 1 && std::memcmp(bytes_.data(), signature, N - 1) == 0;
  }

 private:
  std::span<const std::uint8_t> bytes_;
};

Status Cut(const char* format) { return Status::CorruptData(std::string(format) + " header is cut short"); }

Status Sized(ImageFormat format, std::int64_t width, std::int64_t height, ImageHeader* header) {
  if (width <= 0 || height <= 0) {
    return Status::CorruptData(std::string(ImageFormatName(format)) + " header declares no image size (" +
                               std::to_string(width) + "x" + std::to_string(height) + ")");
  }
  *header = {format, width, height};
  return Status::Ok();
}

// PNG: the signature, then the IHDR chunk (length, "IHDR", width, height
// as big-endian 32-bit integers) must come first (PNG spec, 5.2 and 11.2.2).
Status ReadPng(const Bytes& b, ImageHeader* header) {
  if (!b.Has(8, 16)) return Cut("PNG");
  if (b.At(12) != 'I' || b.At(13) != 'H' || b.At(14) != 'D' || b.At(15) != 'R')
    return Status::CorruptData("PNG header: the first chunk is not IHDR");
  return Sized(ImageFormat::kPng, b.Read(16, 4, true), b.Read(20, 4, true), header);
}

// BMP: the DIB header's size says which one follows the 14-byte file
// header: OS/2's 12-byte core header (16-bit sizes) or Windows' 40 bytes
// and more (32-bit signed; a negative height is a top-down image).
Status ReadBmp(const Bytes& b, ImageHeader* header) {
  if (!b.Has(14, 4)) return Cut("BMP");
  const std::uint32_t dib = b.Read(14, 4, false);
  if (dib == 12) {
    if (!b.Has(18, 4)) return Cut("BMP");
    return Sized(ImageFormat::kBmp, b.Read(18, 2, false), b.Read(20, 2, false), header);
  }
  if (dib < 40) return Status::CorruptData("BMP header: unknown DIB header of " + std::to_string(dib) + " bytes");
  if (!b.Has(18, 8)) return Cut("BMP");
  const auto width = static_cast<std::int32_t>(b.Read(18, 4, false));
  const auto height = static_cast<std::int32_t>(b.Read(22, 4, false));
  return Sized(ImageFormat::kBmp, width, height == INT32_MIN ? 0 : (height < 0 ? -std::int64_t{height} : height),
               header);
}

// PNM (P1-P6): the magic, then width and height as decimal text, each
// after whitespace and '#' comments (Netpbm's pnm(5)).
Status ReadPnm(const Bytes& b, ImageHeader* header) {
  if (b.size() < 2 || b.At(1) < '1' || b.At(1) > '6') {
    return Status::InvalidArgument("PNM header: only P1-P6 (PBM, PGM, PPM) are read, not PAM or PFM");
  }
  std::size_t at = 2;
  std::array<std::int64_t, 2> size{};
  for (std::int64_t& value : size) {
    while (at < b.size() && (std::isspace(b.At(at)) || b.At(at) == '#')) {
      if (b.At(at) == '#') {
        while (at < b.size() && b.At(at) != '\n' && b.At(at) != '\r') ++at;
      } else {
        ++at;
      }
    }
    if (at >= b.size() || !std::isdigit(b.At(at))) return Status::CorruptData("PNM header: no image size");
    int digits = 0;
    for (; at < b.size() && std::isdigit(b.At(at)); ++at) {
      if (++digits > 10) return Status::CorruptData("PNM header: a size of more than 10 digits");
      value = value * 10 + (b.At(at) - '0');
    }
    // A number runs to the next whitespace: one cut short is not a size.
    if (at >= b.size()) return Cut("PNM");
  }
  return Sized(ImageFormat::kPnm, size[0], size[1], header);
}

// TIFF: the byte order, then the first IFD's ImageWidth (256) and
// ImageLength (257) entries, SHORT or LONG (TIFF 6.0, section 2 and 8).
Status ReadTiff(const Bytes& b, ImageHeader* header) {
  const bool big = b.At(0) == 'M';
  if (!b.Has(2, 6)) return Cut("TIFF");
  const std::uint32_t magic = b.Read(2, 2, big);
  if (magic == 43) return Status::InvalidArgument("TIFF header: BigTIFF is not read");
  if (magic != 42) return Status::CorruptData("TIFF header: bad magic number " + std::to_string(magic));
  const std::uint32_t ifd = b.Read(4, 4, big);
  if (!b.Has(ifd, 2)) return Cut("TIFF");
  const std::uint32_t entries = b.Read(ifd, 2, big);
  std::int64_t width = 0, height = 0;
  for (std::uint32_t i = 0; i < entries; ++i) {
    const std::size_t entry = ifd + 2 + std::size_t{12} * i;
    if (!b.Has(entry, 12)) return Cut("TIFF");
    const std::uint32_t tag = b.Read(entry, 2, big), type = b.Read(entry + 2, 2, big);
    if (tag != 256 && tag != 257) continue;
    if (type != 3 && type != 4) return Status::CorruptData("TIFF header: image size of type " + std::to_string(type));
    const std::int64_t value = b.Read(entry + 8, type == 3 ? 2 : 4, big);
    (tag == 256 ? width : height) = value;
  }
  return Sized(ImageFormat::kTiff, width, height, header);
}

}  // namespace

const char* ImageFormatName(ImageFormat format) {
  switch (format) {
    case ImageFormat::kJpeg: return "JPEG";
    case ImageFormat::kPng: return "PNG";
    case ImageFormat::kBmp: return "BMP";
    case ImageFormat::kPnm: return "PNM";
    case ImageFormat::kTiff: return "TIFF";
  }
  return "image";
}

Status ReadImageHeader(const std::uint8_t* data, std::size_t size, ImageHeader* header) {
  *header = ImageHeader{};
  const std::span<const std::uint8_t> bytes(data, size);
  const Bytes b(bytes);
  if (b.StartsWith("\xFF\xD8\xFF")) {
    int width = 0, height = 0;
    Status status = ReadJpegSize(bytes, &width, &height);
    if (!status.ok()) return status;
    return Sized(ImageFormat::kJpeg, width, height, header);
  }
  if (b.StartsWith("\x89PNG\r\n\x1A\n")) return ReadPng(b, header);
  if (b.StartsWith("BM")) return ReadBmp(b, header);
  if (b.StartsWith("II*") || b.StartsWith("II+") || b.StartsWith("MM\0*") || b.StartsWith("MM\0+")) {
    return ReadTiff(b, header);
  }
  if (b.size() >= 2 && b.At(0) == 'P' && std::isalnum(b.At(1))) return ReadPnm(b, header);
  return Status::CorruptData("not a JPEG, PNG, BMP, PNM or TIFF file (unknown signature)");
}

Status CheckImagePixels(std::int64_t width, std::int64_t height, std::int64_t max_pixels, std::string_view what) {
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  if (width <= 0 || height <= 0) return Status::InvalidArgument(std::string(what) + " of " + size + " pixels: empty");
  // Divided, not multiplied: a PNM header's sizes can reach 10^10 each.
  if (width <= max_pixels / height) return Status::Ok();
  return Status::InvalidArgument(std::string(what) + " declares " + size + " pixels, more than the limit of " +
                                 std::to_string(max_pixels) +
                                 ": an image bomb, or a camera larger than retrace is set up for");
}

}  // namespace retrace

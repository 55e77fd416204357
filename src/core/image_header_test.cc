#include "retrace/core/image_header.h"

#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "retrace/core/image.h"
#include "retrace/core/jpeg.h"

namespace retrace {
namespace {

std::vector<std::uint8_t> Encoded(const std::string& extension, int width, int height, int channels = 1) {
  cv::Mat image(height, width, channels == 1 ? CV_8UC1 : CV_8UC3, cv::Scalar::all(90));
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(extension, image, bytes)) << extension;
  return bytes;
}

void PutBigEndian32(std::vector<std::uint8_t>* bytes, std::size_t at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) (*bytes)[at + i] = static_cast<std::uint8_t>(value >> (24 - 8 * i));
}

TEST(ImageHeader, ReadsTheSizeOfEveryFormatRetraceReads) {
  struct Case {
    std::string extension;
    ImageFormat format;
    int channels;
  };
  for (const Case& c :
       {Case{".jpg", ImageFormat::kJpeg, 1}, Case{".jpg", ImageFormat::kJpeg, 3}, Case{".png", ImageFormat::kPng, 1},
        Case{".bmp", ImageFormat::kBmp, 3}, Case{".pgm", ImageFormat::kPnm, 1}, Case{".ppm", ImageFormat::kPnm, 3},
        Case{".tiff", ImageFormat::kTiff, 1}, Case{".tiff", ImageFormat::kTiff, 3}}) {
    const std::vector<std::uint8_t> bytes = Encoded(c.extension, 321, 123, c.channels);
    ImageHeader header;
    ASSERT_TRUE(ReadImageHeader(bytes.data(), bytes.size(), &header).ok()) << c.extension;
    EXPECT_EQ(header.format, c.format) << c.extension;
    EXPECT_EQ(header.width, 321) << c.extension;
    EXPECT_EQ(header.height, 123) << c.extension;
  }
}

TEST(ImageHeader, PnmCommentsAndATopDownBmpAreRead) {
  const std::string pgm = "P5\n# made by hand\n  640 # width\n480\n255\n";
  ImageHeader header;
  ASSERT_TRUE(ReadImageHeader(reinterpret_cast<const std::uint8_t*>(pgm.data()), pgm.size(), &header).ok());
  EXPECT_EQ(header.width, 640);
  EXPECT_EQ(header.height, 480);
  std::vector<std::uint8_t> bmp = Encoded(".bmp", 40, 30, 3);
  const std::int32_t top_down = -30;
  std::memcpy(&bmp[22], &top_down, 4);  // little-endian hosts, as the BMP field
  ASSERT_TRUE(ReadImageHeader(bmp.data(), bmp.size(), &header).ok());
  EXPECT_EQ(header.height, 30);
}

TEST(ImageHeader, ABombIsSeenBeforeDecoding) {
  // A small PNG whose IHDR now declares 60000 x 60000 (3.6 GP).
  std::vector<std::uint8_t> png = Encoded(".png", 16, 16);
  PutBigEndian32(&png, 16, 60000);
  PutBigEndian32(&png, 20, 60000);
  ImageHeader header;
  ASSERT_TRUE(ReadImageHeader(png.data(), png.size(), &header).ok());
  EXPECT_EQ(header.width * header.height, std::int64_t{60000} * 60000);
  const Status refused = CheckImagePixels(header.width, header.height, kMaxImagePixels, "bomb.png");
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("bomb.png declares 60000x60000"), std::string::npos) << refused.message();
  EXPECT_TRUE(CheckImagePixels(7000, 7000, kMaxImagePixels, "x").ok());
  // Sizes whose product overflows 64 bits are refused, not wrapped.
  EXPECT_FALSE(CheckImagePixels(9999999999, 9999999999, kMaxImagePixels, "x").ok());
  EXPECT_FALSE(CheckImagePixels(0, 10, kMaxImagePixels, "x").ok());
}

TEST(ImageHeader, AJpegBombIsRefusedByTheDecoderBeforeItAllocates) {
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(EncodeJpeg(cv::Mat(16, 16, CV_8UC1, cv::Scalar(7)), 90, &jpeg).ok());
  // The SOF0 segment: FF C0, length, precision, then height and width (16 bits each).
  std::size_t sof = 0;
  for (std::size_t i = 0; i + 1 < jpeg.size(); ++i) {
    if (jpeg[i] == 0xFF && jpeg[i + 1] == 0xC0) {
      sof = i;
      break;
    }
  }
  ASSERT_GT(sof, 0u);
  jpeg[sof + 5] = jpeg[sof + 7] = 0xEA;  // 60000 = 0xEA60
  jpeg[sof + 6] = jpeg[sof + 8] = 0x60;
  ImageHeader header;
  ASSERT_TRUE(ReadImageHeader(jpeg.data(), jpeg.size(), &header).ok());
  EXPECT_EQ(header.width, 60000);
  cv::Mat image;
  EXPECT_EQ(DecodeJpeg(jpeg, &image).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(image.empty());
  EXPECT_EQ(DecodeJpeg(jpeg, &image, true, 100).code(), StatusCode::kInvalidArgument) << "a lower limit is honoured";
}

TEST(ImageHeader, EveryTruncationAndUnknownBytesAreRefusedWithoutReadingPastTheEnd) {
  for (const std::string extension : {".jpg", ".png", ".bmp", ".pgm", ".tiff"}) {
    const std::vector<std::uint8_t> bytes = Encoded(extension, 32, 24);
    ImageHeader full;
    ASSERT_TRUE(ReadImageHeader(bytes.data(), bytes.size(), &full).ok()) << extension;
    // Cut anywhere before the size: an error; after it: the size. Never a
    // read past the cut (the sanitizer build checks).
    for (std::size_t cut = 0; cut < std::min<std::size_t>(bytes.size(), 400); ++cut) {
      const std::vector<std::uint8_t> part(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(cut));
      ImageHeader header;
      const Status status = ReadImageHeader(part.data(), part.size(), &header);
      if (status.ok()) {
        EXPECT_EQ(header.width, full.width) << extension << " cut at " << cut;
        EXPECT_EQ(header.height, full.height) << extension << " cut at " << cut;
      }
    }
  }
  const std::string text = "GIF89a is not read";
  ImageHeader header;
  EXPECT_EQ(ReadImageHeader(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), &header).code(),
            StatusCode::kCorruptData);
  const std::string pam = "P7\nWIDTH 4\n";
  EXPECT_EQ(ReadImageHeader(reinterpret_cast<const std::uint8_t*>(pam.data()), pam.size(), &header).code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace retrace

#include "retrace/heading/heading_cue.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "src/testing/test_data.h"

namespace retrace {
namespace {

// A textured world with a bright, flat band on top (sky, for the sky term).
cv::Mat World() {
  cv::Mat world = testing::BlurredNoise(1400, 700, 11, 5.0);
  world(cv::Rect(0, 0, world.cols, 170)).setTo(250);
  for (int x = 100; x < world.cols; x += 260) world(cv::Rect(x, 0, 60, 170)).setTo(60);  // trunks in the sky
  return world;
}

cv::Mat View(const cv::Mat& world, int dx, int dy) {
  const int width = 640, height = 360;
  return world(cv::Rect((world.cols - width) / 2 - dx, 150 - dy, width, height)).clone();
}

TEST(HeadingCue, ComparingCuesIsComputeShiftCurve) {
  const cv::Mat world = World();
  const cv::Mat a = View(world, 0, 0), b = View(world, 70, 8);
  const ImageShiftOptions options;
  ShiftCurve direct, split;
  ASSERT_TRUE(ComputeShiftCurve(a, b, options, &direct).ok());
  ImageCue cue_a, cue_b;
  ASSERT_TRUE(MakeImageCue(a, options, &cue_a).ok());
  ASSERT_TRUE(MakeImageCue(b, options, &cue_b).ok());
  ASSERT_TRUE(CompareImageCues(cue_a, cue_b, options, &split).ok());
  ASSERT_FALSE(direct.empty());
  EXPECT_EQ(split.dx, direct.dx);
  EXPECT_EQ(split.score, direct.score) << "the same arithmetic, to the bit";
  EXPECT_NEAR(direct.Peak(), 70, 8.5);
}

TEST(HeadingCue, TheStoredFormComparesAsTheImage) {
  const cv::Mat world = World();
  const ImageShiftOptions options;
  ImageCue keyframe, decoded;
  ASSERT_TRUE(MakeImageCue(View(world, 0, 0), options, &keyframe).ok());
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(EncodeImageCue(keyframe, options, &bytes).ok());
  // About one byte per 8 x 8 px per bin: 79 x 44 cells x 9 bins at 640x360.
  EXPECT_LT(bytes.size(), 40'000u);
  ASSERT_TRUE(DecodeImageCue(bytes, options, &decoded).ok());
  EXPECT_EQ(decoded.sky, keyframe.sky);
  for (int dx : {-120, -30, 0, 45, 150}) {
    ImageCue frame;
    ASSERT_TRUE(MakeImageCue(View(world, dx, 4), options, &frame).ok());
    ShiftCurve exact, stored;
    ASSERT_TRUE(CompareImageCues(keyframe, frame, options, &exact).ok());
    ASSERT_TRUE(CompareImageCues(decoded, frame, options, &stored).ok());
    EXPECT_EQ(stored.Peak(), exact.Peak()) << "dx " << dx;
    for (std::size_t k = 0; k < exact.score.size(); ++k) EXPECT_NEAR(stored.score[k], exact.score[k], 0.01);
  }
}

TEST(HeadingCue, RefusesWhatItCannotCompare) {
  const cv::Mat world = World();
  ImageShiftOptions options;
  ImageCue a, b;
  ASSERT_TRUE(MakeImageCue(View(world, 0, 0), options, &a).ok());
  ASSERT_TRUE(MakeImageCue(world(cv::Rect(0, 0, 800, 400)), options, &b).ok());
  ShiftCurve curve;
  const Status sizes = CompareImageCues(a, b, options, &curve);
  EXPECT_EQ(sizes.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(sizes.message().find("640x360 vs 800x400"), std::string::npos) << sizes.message();
  EXPECT_TRUE(curve.empty());

  ImageShiftOptions ncc = options;
  ncc.ncc_weight = 0.5;
  EXPECT_EQ(MakeImageCue(View(world, 0, 0), ncc, &a).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeImageCue(cv::Mat(10, 10, CV_8U, cv::Scalar(0)), options, &a).code(), StatusCode::kInvalidArgument);
}

TEST(HeadingCue, DamagedOrForeignBytesAreRefused) {
  const ImageShiftOptions options;
  ImageCue cue, decoded;
  ASSERT_TRUE(MakeImageCue(View(World(), 0, 0), options, &cue).ok());
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(EncodeImageCue(cue, options, &bytes).ok());
  // Every truncation, and every header byte flipped.
  for (std::size_t n = 0; n < bytes.size(); n += n < 200 ? 1 : 997) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_EQ(DecodeImageCue(cut, options, &decoded).code(), StatusCode::kCorruptData) << n << " bytes";
    EXPECT_EQ(decoded.image_width, 0);
  }
  for (std::size_t i = 0; i < 32; ++i) {
    std::vector<std::uint8_t> flipped = bytes;
    flipped[i] ^= 0x80;
    EXPECT_FALSE(DecodeImageCue(flipped, options, &decoded).ok()) << "header byte " << i;
  }
  ImageShiftOptions other = options;
  other.orientation_cell = 16;
  EXPECT_EQ(DecodeImageCue(bytes, other, &decoded).code(), StatusCode::kFailedPrecondition);
  // Options the stored content does not depend on may differ.
  other = options;
  other.sky_weight = 0.3;
  other.template_width = 0.5;
  EXPECT_TRUE(DecodeImageCue(bytes, other, &decoded).ok());
}

}  // namespace
}  // namespace retrace

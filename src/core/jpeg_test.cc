#include "retrace/core/jpeg.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace retrace {
namespace {

// A smooth scene with edges: what a thumbnail looks like to the codec.
cv::Mat Scene(int type) {
  cv::Mat grey(96, 160, CV_8UC1);
  for (int y = 0; y < grey.rows; ++y) {
    for (int x = 0; x < grey.cols; ++x) grey.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(x + y);
  }
  cv::rectangle(grey, {40, 20, 50, 40}, cv::Scalar(240), cv::FILLED);
  if (type == CV_8UC1) return grey;
  cv::Mat colour;
  cv::cvtColor(grey, colour, type == CV_8UC3 ? cv::COLOR_GRAY2BGR : cv::COLOR_GRAY2BGRA);
  return colour;
}

TEST(Jpeg, GreyRoundTripIsClose) {
  const cv::Mat scene = Scene(CV_8UC1);
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(EncodeJpeg(scene, 90, &jpeg).ok());
  EXPECT_LT(jpeg.size(), scene.total());  // it compresses
  cv::Mat back;
  ASSERT_TRUE(DecodeJpeg(jpeg, &back).ok());
  ASSERT_EQ(back.size(), scene.size());
  ASSERT_EQ(back.type(), CV_8UC1);
  EXPECT_GT(cv::PSNR(scene, back), 35);
}

TEST(Jpeg, ColourInputsAndColourOutput) {
  for (int type : {CV_8UC3, CV_8UC4}) {
    std::vector<std::uint8_t> jpeg;
    ASSERT_TRUE(EncodeJpeg(Scene(type), 90, &jpeg).ok());
    cv::Mat bgr, grey;
    ASSERT_TRUE(DecodeJpeg(jpeg, &bgr, /*grey=*/false).ok());
    EXPECT_EQ(bgr.type(), CV_8UC3);
    ASSERT_TRUE(DecodeJpeg(jpeg, &grey).ok());
    EXPECT_GT(cv::PSNR(Scene(CV_8UC1), grey), 35);
  }
}

TEST(Jpeg, ReadsAndWritesWhatOpenCvDoes) {
  // Routes taught before retrace used TurboJPEG hold imgcodecs' thumbnails.
  const cv::Mat scene = Scene(CV_8UC1);
  std::vector<std::uint8_t> theirs, ours;
  ASSERT_TRUE(cv::imencode(".jpg", scene, theirs, {cv::IMWRITE_JPEG_QUALITY, 90}));
  cv::Mat decoded;
  ASSERT_TRUE(DecodeJpeg(theirs, &decoded).ok());
  EXPECT_GT(cv::PSNR(scene, decoded), 35);
  ASSERT_TRUE(EncodeJpeg(scene, 90, &ours).ok());
  const cv::Mat by_opencv = cv::imdecode(ours, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(by_opencv.empty());
  EXPECT_GT(cv::PSNR(scene, by_opencv), 35);
}

TEST(Jpeg, RefusesWhatIsNotAWholeJpeg) {
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(EncodeJpeg(Scene(CV_8UC1), 90, &jpeg).ok());
  cv::Mat image;
  const std::vector<std::uint8_t> truncated(jpeg.begin(), jpeg.begin() + jpeg.size() / 2);
  EXPECT_EQ(DecodeJpeg(truncated, &image).code(), StatusCode::kCorruptData);
  EXPECT_TRUE(image.empty());
  const std::vector<std::uint8_t> garbage(500, 0x5a);
  EXPECT_EQ(DecodeJpeg(garbage, &image).code(), StatusCode::kCorruptData);
  EXPECT_FALSE(DecodeJpeg({}, &image).ok());
}

TEST(Jpeg, RefusesBadEncoderInput) {
  std::vector<std::uint8_t> jpeg;
  EXPECT_FALSE(EncodeJpeg(cv::Mat(), 90, &jpeg).ok());
  EXPECT_FALSE(EncodeJpeg(cv::Mat(8, 8, CV_32FC1), 90, &jpeg).ok());
  const Status status = EncodeJpeg(Scene(CV_8UC1), 0, &jpeg);
  EXPECT_NE(status.message().find("quality"), std::string::npos);
}

TEST(Jpeg, EncodesARegionOfInterest) {
  const cv::Mat scene = Scene(CV_8UC1);
  const cv::Mat roi = scene(cv::Rect(10, 10, 50, 30));  // not continuous
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(EncodeJpeg(roi, 95, &jpeg).ok());
  cv::Mat back;
  ASSERT_TRUE(DecodeJpeg(jpeg, &back).ok());
  EXPECT_EQ(back.size(), roi.size());
  EXPECT_GT(cv::PSNR(roi, back), 35);
}

}  // namespace
}  // namespace retrace

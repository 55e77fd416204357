#include "retrace/sim_vehicle/rtp_video.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <random>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/fly/camera_source.h"
#include "src/testing/scripted_autopilot.h"

namespace retrace::sim_vehicle {
namespace {

namespace fs = std::filesystem;

cv::Mat Pattern(int width, int height) {
  cv::Mat pattern(height, width, CV_8UC1);
  cv::randu(pattern, 0, 255);
  cv::GaussianBlur(pattern, pattern, cv::Size(0, 0), 3);
  cv::normalize(pattern, pattern, 0, 255, cv::NORM_MINMAX);
  return pattern;
}

// 320x240 at 20 Hz on a free loopback port, a key frame every 0.5 s.
RtpVideoOptions SmallStream() {
  RtpVideoOptions options;
  options.port = testing::FreeLoopbackUdpPort();
  options.width = 320;
  options.height = 240;
  options.key_frame_interval_s = 0.5;
  return options;
}

// An FFmpeg built without libx264 cannot send H.264: nothing to test.
bool NoX264(const Status& opened) { return !opened.ok() && opened.message().find("libx264") != std::string::npos; }

TEST(RtpVideo, OptionsAreChecked) {
  RtpVideoOptions options;
  EXPECT_TRUE(options.Check().ok());
  options.width = 641;
  EXPECT_NE(options.Check().message().find("even"), std::string::npos);
  options = {};
  options.host = "a/b";
  EXPECT_FALSE(options.Check().ok());
  options = {};
  options.port = 0;
  EXPECT_FALSE(options.Check().ok());
  RtpVideoSender sender;
  EXPECT_EQ(sender.Send(cv::Mat(360, 640, CV_8UC1)).code(), StatusCode::kFailedPrecondition);
}

// The sender's stream, opened from its SDP file by the same CameraSource
// `retrace fly --camera FILE.sdp` uses: pictures arrive, the size is kept,
// and what arrives is what was sent (H.264 is lossy: PSNR, not equality).
TEST(RtpVideo, RetraceFlyReceivesWhatTheSimulatedCameraSends) {
  const RtpVideoOptions options = SmallStream();
  RtpVideoSender sender;
  const Status opened = sender.Open(options);
  if (NoX264(opened)) GTEST_SKIP() << opened.message();
  ASSERT_TRUE(opened.ok()) << opened.message();
  EXPECT_NE(sender.sdp().find("H264/90000"), std::string::npos) << sender.sdp();
  const fs::path sdp = fs::temp_directory_path() / ("retrace_rtp_test_" + std::to_string(getpid()) + ".sdp");
  ASSERT_TRUE(sender.WriteSdp(sdp.string()).ok());
  EXPECT_EQ(ClassifyCameraSource(sdp.string()), CameraKind::kStream);
  EXPECT_FALSE(sender.WriteSdp("/nonexistent-dir/x.sdp").ok());

  const cv::Mat pattern = Pattern(options.width, options.height);
  std::atomic<bool> stop{false};
  Status sent;
  std::thread camera([&] {
    for (int i = 0; i < 400 && !stop && sent.ok(); ++i) {
      sent = sender.Send(pattern);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  CameraSource source;
  CameraOptions camera_options;
  camera_options.source = sdp.string();
  const Status status = source.Open(camera_options);
  int received = 0;
  double best_psnr = 0;
  CameraFrame frame;
  while (status.ok() && received < 10 && source.Next(&frame, std::chrono::milliseconds(3000)).ok()) {
    ++received;
    ASSERT_EQ(frame.image.cols, options.width);
    ASSERT_EQ(frame.image.rows, options.height);
    cv::Mat grey = frame.image;
    if (grey.channels() == 3) cv::cvtColor(grey, grey, cv::COLOR_BGR2GRAY);
    best_psnr = std::max(best_psnr, cv::PSNR(grey, pattern));
  }
  stop = true;
  camera.join();
  source.Close();
  fs::remove(sdp);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_TRUE(sent.ok()) << sent.message();
  EXPECT_EQ(received, 10);
  EXPECT_GT(best_psnr, 28) << "the pictures received are not the ones sent";
}

// A video link that drops out for 1.5 s (longer than the camera's read
// timeout) and comes back: frames flow again, and the stall is counted.
TEST(RtpVideo, AStreamThatStallsComesBack) {
  const RtpVideoOptions options = SmallStream();
  RtpVideoSender sender;
  const Status opened = sender.Open(options);
  if (NoX264(opened)) GTEST_SKIP() << opened.message();
  ASSERT_TRUE(opened.ok()) << opened.message();
  const fs::path sdp = fs::temp_directory_path() / ("retrace_rtp_stall_" + std::to_string(getpid()) + ".sdp");
  ASSERT_TRUE(sender.WriteSdp(sdp.string()).ok());
  const cv::Mat pattern = Pattern(options.width, options.height);
  std::atomic<bool> stop{false}, paused{false};
  std::thread camera([&] {
    for (int i = 0; i < 600 && !stop; ++i) {
      if (!paused) (void)sender.Send(pattern);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  CameraSource source;
  CameraOptions camera_options;
  camera_options.source = sdp.string();
  const Status status = source.Open(camera_options);
  CameraFrame frame;
  int before = 0, after = 0;
  while (status.ok() && before < 10 && source.Next(&frame, std::chrono::milliseconds(3000)).ok()) ++before;
  paused = true;
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  while (source.Next(&frame, std::chrono::milliseconds(0)).ok()) {
  }
  paused = false;
  while (status.ok() && after < 10 && source.Next(&frame, std::chrono::milliseconds(5000)).ok()) ++after;
  stop = true;
  camera.join();
  const CameraCounters counters = source.counters();
  source.Close();
  fs::remove(sdp);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(before, 10);
  EXPECT_EQ(after, 10) << "the stream did not come back after the stall";
  EXPECT_GE(counters.stalls, 1u);
}

}  // namespace
}  // namespace retrace::sim_vehicle

// The live camera on a real video file (opencv-doc's vtest.avi), and the
// Flight loop end to end: a route taught from that video, repeated from it
// through the Navigator, over loopback UDP to a scripted PX4 (heartbeat,
// ATTITUDE, DISTANCE_SENSOR, LOCAL_POSITION_NED) that counts the
// set-points and hands control back to the pilot midway.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "retrace/fly/camera_source.h"
#include "retrace/fly/flight.h"
#include "retrace/navigator/navigator_options.h"
#include "src/testing/scripted_autopilot.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

std::optional<std::string> Video() {
  const auto dir = testing::OpenCvSampleDir();
  if (!dir) return std::nullopt;
  const std::string path = *dir + "/vtest.avi";
  return fs::exists(path) ? std::optional(path) : std::nullopt;
}

TEST(CameraSource, ClassifiesSources) {
  EXPECT_EQ(ClassifyCameraSource("0"), CameraKind::kDeviceIndex);
  EXPECT_EQ(ClassifyCameraSource("/dev/video2"), CameraKind::kDevicePath);
  EXPECT_EQ(ClassifyCameraSource("udpsrc port=5600 ! application/x-rtp ! rtph264depay ! avdec_h264 ! appsink"),
            CameraKind::kGStreamer);
  EXPECT_EQ(ClassifyCameraSource("rtsp://192.168.1.10:8554/main"), CameraKind::kStream);
  if (const auto video = Video()) {
    EXPECT_EQ(ClassifyCameraSource(*video), CameraKind::kFile);
  }
}

TEST(CameraSource, AFilePlaysAtItsOwnRateNewestFrameFirst) {
  const auto video = Video();
  if (!video) GTEST_SKIP() << testing::MissingSampleMessage("vtest.avi");
  CameraSource camera;
  ASSERT_TRUE(camera.Open({*video}).ok());
  CameraFrame first, frame;
  ASSERT_TRUE(camera.Next(&first, milliseconds(2000)).ok());
  EXPECT_EQ(first.image.size(), cv::Size(768, 576));
  // Taking frames late drops the ones in between: the newest is handed on.
  std::this_thread::sleep_for(milliseconds(400));
  ASSERT_TRUE(camera.Next(&frame, milliseconds(2000)).ok());
  EXPECT_GT(frame.number, first.number + 1);
  EXPECT_GT(frame.stamp_s, first.stamp_s);
  const CameraCounters counters = camera.counters();
  EXPECT_EQ(counters.delivered, 2u);
  EXPECT_GE(counters.dropped, 1u);
  // Paced at the file's frame rate: far fewer frames than an unpaced read
  // would give in the same 0.4 s (vtest.avi is 10 fps).
  EXPECT_LT(frame.number, 40u);
}

TEST(CameraSource, SaysWhatCannotBeOpened) {
  CameraSource camera;
  Status status = camera.Open({""});
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  status = camera.Open({"/dev/retrace-no-such-camera"});
  EXPECT_EQ(status.code(), StatusCode::kIoError);
  EXPECT_NE(status.message().find("retrace-no-such-camera"), std::string::npos) << status.message();
  const std::string text = (fs::temp_directory_path() / ("retrace_not_video_" + std::to_string(getpid()))).string();
  std::ofstream(text) << "not a video\n";
  status = camera.Open({text});
  EXPECT_FALSE(status.ok());
  fs::remove(text);
}

// Frames over the limit are refused when the source opens, not one by one
// (which would look like a camera that sends nothing).
TEST(CameraSource, RefusesASourceWhoseFramesAreTooLargeAtOnce) {
  const auto video = Video();
  if (!video) GTEST_SKIP() << testing::MissingSampleMessage("vtest.avi");
  CameraSource camera;
  CameraOptions options;
  options.source = *video;
  options.max_pixels = 100000;  // vtest.avi is 768x576
  const Status status = camera.Open(options);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("768x576"), std::string::npos) << status.message();
}

class FlightLoop : public ::testing::Test {
 protected:
  void SetUp() override {
    video_ = Video();
    if (!video_) GTEST_SKIP() << testing::MissingSampleMessage("vtest.avi");
    route_ = (fs::temp_directory_path() / ("retrace_fly_test_" + std::to_string(getpid()) + ".route")).string();
    fs::remove(route_);
    // The teach: the first 60 frames of the video, read unpaced, a keyframe
    // every 5 (the camera is static, so the view alone would give two),
    // heading and height as the scripted autopilot will report them.
    NavigatorOptions teach;
    teach.teach.every_n_frames = 5;
    Navigator teacher(teach);
    ASSERT_TRUE(teacher.StartTeach(route_, false).ok());
    CameraSource camera;
    CameraOptions options{*video_};
    options.pace_files = false;
    ASSERT_TRUE(camera.Open(options).ok());
    CameraFrame frame;
    for (int i = 0; i < 60 && camera.Next(&frame, milliseconds(2000)).ok(); ++i) {
      const double t = 0.1 * i;
      teacher.OnTelemetry({t, 57.3, 1.5});
      (void)teacher.OnFrame(frame.image, t);
    }
    TeachTotals totals;
    ASSERT_TRUE(teacher.StopTeach(&totals).ok());
    ASSERT_GE(totals.keyframes, 10);
  }
  void TearDown() override { fs::remove(route_); }
  std::optional<std::string> video_;
  std::string route_;
};

TEST_F(FlightLoop, CommandsInOffboardAndStopsTheMomentThePilotTakesOver) {
  const std::string port = std::to_string(testing::FreeLoopbackUdpPort());
  testing::ScriptedAutopilot px4("udpin://127.0.0.1:" + port);
  ASSERT_TRUE(px4.opened());
  std::unique_ptr<mavlink::Transport> transport;
  ASSERT_TRUE(mavlink::OpenTransport("udpout://127.0.0.1:" + port, &transport).ok());
  mavlink::VehicleLink link(std::move(transport));
  Navigator navigator;
  ASSERT_TRUE(navigator.StartRepeat(route_, 0).ok());
  CameraSource camera;
  ASSERT_TRUE(camera.Open({*video_}).ok());
  Flight flight(&navigator, &link, &camera);
  int frames = 0, commanded = 0;
  double flown_s = 0;
  const double start = SteadySeconds();
  while (flight.end() == FlightEnd::kRunning && SteadySeconds() - start < 20) {
    const FlightTick tick = flight.Step(milliseconds(20));
    frames += tick.frame ? 1 : 0;
    commanded += tick.sent && tick.gate.action == mavlink::GateAction::kCommand ? 1 : 0;
    if (tick.frame && tick.result.odometer_fix_keyframe == 0) flown_s = tick.result.odometer_flown_s;
    if (tick.vehicle.forward_speed_mps) {
      EXPECT_NEAR(*tick.vehicle.forward_speed_mps, testing::ScriptedAutopilot::kDriftAheadMps, 1e-4);
      EXPECT_NEAR(*tick.vehicle.lateral_speed_mps, 0, 1e-4);
    }
    if (frames == 15) px4.LeaveOffboard();
  }
  EXPECT_EQ(flight.end(), FlightEnd::kPilotTookOver) << flight.end_reason();
  // The autopilot's ground velocity reached the navigator: the route
  // odometer counted from where the repeat was started.
  EXPECT_GT(flown_s, 0) << "the route odometer never ran on LOCAL_POSITION_NED's velocity";
  EXPECT_GT(commanded, 5) << "the repeat commanded the vehicle while it was in OFFBOARD";
  EXPECT_GT(px4.setpoints_in_offboard(), 5);
  // The heartbeat saying POSCTL reaches the link within one of its periods;
  // what the link had sent before that may still arrive, nothing after.
  EXPECT_LE(px4.setpoints_after_leaving(), 5) << "set-points after the pilot took over";
}

}  // namespace
}  // namespace retrace

// The live camera on a real video file (opencv-doc's vtest.avi), and the
// Flight loop end to end: a route taught from that video, repeated from it
// through the Navigator, over loopback UDP to a scripted PX4 (heartbeat,
// ATTITUDE, DISTANCE_SENSOR, LOCAL_POSITION_NED) that counts the
// set-points and hands control back to the pilot midway; and the asking
// for OFFBOARD against the simulated PX4's own rules (AutopilotModel), in
// memory.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "retrace/fly/camera_source.h"
#include "retrace/fly/flight.h"
#include "retrace/mavlink/messages.h"
#include "retrace/navigator/navigator_options.h"
#include "retrace/sim_vehicle/autopilot_model.h"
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

// The scripted PX4 on a free loopback port, and the link to it (null when
// either could not be opened).
struct LoopbackPx4 {
  LoopbackPx4() : port(std::to_string(testing::FreeLoopbackUdpPort())), px4("udpin://127.0.0.1:" + port) {
    std::unique_ptr<mavlink::Transport> transport;
    if (px4.opened() && mavlink::OpenTransport("udpout://127.0.0.1:" + port, &transport).ok()) {
      link = std::make_unique<mavlink::VehicleLink>(std::move(transport));
    }
  }
  std::string port;
  testing::ScriptedAutopilot px4;
  std::unique_ptr<mavlink::VehicleLink> link;
};

class FlightLoop : public ::testing::Test {
 protected:
  void SetUp() override {
    video_ = Video();
    if (!video_) GTEST_SKIP() << testing::MissingSampleMessage("vtest.avi");
    route_ = (fs::temp_directory_path() / ("retrace_fly_test_" + std::to_string(getpid()) + ".route")).string();
    fs::remove(route_);
    // The teach: the first 150 frames of the video, read unpaced, a keyframe
    // every 5 (the camera is static, so the view alone would give two),
    // heading and height as the scripted autopilot will report them. The
    // repeat of a static view reaches the end of so many in about 8 s,
    // after what any test here needs to see.
    NavigatorOptions teach;
    teach.teach.every_n_frames = 5;
    Navigator teacher(teach);
    ASSERT_TRUE(teacher.StartTeach(route_, false).ok());
    CameraSource camera;
    CameraOptions options{*video_};
    options.pace_files = false;
    ASSERT_TRUE(camera.Open(options).ok());
    CameraFrame frame;
    for (int i = 0; i < 150 && camera.Next(&frame, milliseconds(2000)).ok(); ++i) {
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
  LoopbackPx4 vehicle;
  ASSERT_TRUE(vehicle.link) << "no loopback link to the scripted PX4";
  testing::ScriptedAutopilot& px4 = vehicle.px4;
  mavlink::VehicleLink& link = *vehicle.link;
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

// A camera that sees nothing of the route: the navigator, not the gate,
// decides that a vehicle lost for longer than hover_when_lost_s hovers, and
// the flight says so while it sends that hover.
TEST_F(FlightLoop, SaysTheNavigatorHoversOnceLostForLongerThanItsRule) {
  const std::string blank_video = route_ + ".blank.avi";
  {
    cv::VideoWriter writer(blank_video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 20, {768, 576}, false);
    ASSERT_TRUE(writer.isOpened());
    const cv::Mat grey(576, 768, CV_8UC1, cv::Scalar(128));
    for (int i = 0; i < 160; ++i) writer.write(grey);
  }
  LoopbackPx4 vehicle;
  ASSERT_TRUE(vehicle.link) << "no loopback link to the scripted PX4";
  mavlink::VehicleLink& link = *vehicle.link;
  NavigatorOptions options;
  options.hover_when_lost_s = 1.0;
  options.ground_velocity.enabled = false;  // as `retrace fly` flies: the autopilot holds over the ground
  Navigator navigator(options);
  ASSERT_TRUE(navigator.StartRepeat(route_, 0).ok());
  CameraSource camera;
  ASSERT_TRUE(camera.Open({blank_video}).ok());
  Flight flight(&navigator, &link, &camera);
  int blind = 0, hovered = 0;
  std::string reason;
  const double start = SteadySeconds();
  while (flight.end() == FlightEnd::kRunning && SteadySeconds() - start < 7 && hovered < 10) {
    const FlightTick tick = flight.Step(milliseconds(20));
    if (!tick.sent || tick.gate.action != mavlink::GateAction::kCommand) continue;
    if (tick.gate.reason.find("the navigator hovers") != std::string::npos) {
      if (reason.empty()) reason = tick.gate.reason;
      hovered += tick.sent_command.forward_mps == 0 && tick.sent_command.lateral_mps == 0 ? 1 : 0;
    } else if (reason.empty()) {
      blind += tick.sent_command.forward_mps > 0 ? 1 : 0;
    }
  }
  fs::remove(blank_video);
  EXPECT_GT(blind, 0) << "lost at first, the engine flies on at the lost speed";
  EXPECT_EQ(hovered, 10) << "no hover said while lost for over 1 s";
  double lost_s = 0;
  ASSERT_EQ(std::sscanf(reason.c_str(), "lost for %lf s", &lost_s), 1) << reason;
  EXPECT_GE(lost_s, 1.0) << reason;  // past the rule, printed to 0.1 s
}

// The simulated PX4 as the far end of the link, in memory, on the
// steady clock the Flight runs on. `drop_set_mode` loses every DO_SET_MODE
// on the way, as a radio out of range would.
class ModelTransport final : public mavlink::Transport {
 public:
  ModelTransport(sim_vehicle::AutopilotModel* model, bool drop_set_mode)
      : model_(model), drop_set_mode_(drop_set_mode) {}
  Status Send(const std::uint8_t* bytes, std::size_t size) override {
    std::vector<mavlink::Frame> frames;
    parser_.Feed(bytes, size, &frames);
    for (const mavlink::Frame& frame : frames) {
      mavlink::CommandLong command;
      const bool set_mode = mavlink::Decode(frame, &command) && command.command == mavlink::kCmdDoSetMode;
      if (set_mode) {
        ++set_mode_sent;
        if (drop_set_mode_) continue;
      }
      model_->OnFrame(frame, SteadySeconds());
    }
    return Status::Ok();
  }
  Status Receive(std::vector<std::uint8_t>* bytes, std::chrono::milliseconds) override {
    sim_vehicle::AutopilotReadings readings;
    readings.heading_deg = 57.3;  // as taught
    readings.range_m = 1.5;
    model_->Tick(SteadySeconds(), readings, bytes);
    return Status::Ok();
  }
  std::string Describe() const override { return "simulated PX4 in memory"; }
  int set_mode_sent = 0;

 private:
  sim_vehicle::AutopilotModel* model_;
  bool drop_set_mode_;
  mavlink::Parser parser_{mavlink::FindMessage};
};

struct AskedFlight {
  FlightEnd end = FlightEnd::kRunning;
  bool in_offboard = false;
  int set_mode_sent = 0, set_mode_after_offboard = 0;
  std::vector<std::string> problems;
  std::string setup_error;  // the flight could not start
  std::string Problems() const {
    std::string all;
    for (const std::string& p : problems) all += "\n  " + p;
    return all;
  }
};

// Repeats the route with --set-mode against a PX4 that starts armed in
// POSCTL, for up to `seconds`; once in OFFBOARD, `pilot_switch_after_s`
// later the pilot switches back to POSCTL.
AskedFlight FlyAskingForOffboard(const std::string& video, const std::string& route,
                                 const sim_vehicle::AutopilotModelOptions& px4, bool drop_set_mode, double seconds,
                                 double pilot_switch_after_s = 1.0) {
  // The camera is static: the repeat finds the whole route alike and
  // reaches its end within seconds. A flight stops once in OFFBOARD and
  // taken over, or 1.5 s after a problem (to see nothing more is sent).
  constexpr double kSettleS = 1.5;
  AskedFlight result;
  sim_vehicle::AutopilotModel model(px4);
  auto owned = std::make_unique<ModelTransport>(&model, drop_set_mode);
  ModelTransport* wire = owned.get();
  mavlink::VehicleLink link(std::move(owned));
  Navigator navigator;
  Status status = navigator.StartRepeat(route, 0);
  CameraSource camera;
  if (status.ok()) status = camera.Open({video});
  if (!status.ok()) {
    result.setup_error = status.ToString();
    return result;
  }
  FlightOptions options;
  options.set_mode = true;
  Flight flight(&navigator, &link, &camera, options);
  const double start = SteadySeconds();
  double offboard_since = -1, problem_since = -1;
  while (flight.end() == FlightEnd::kRunning && SteadySeconds() - start < seconds &&
         !(problem_since >= 0 && SteadySeconds() - problem_since > kSettleS)) {
    const FlightTick tick = flight.Step(milliseconds(20));
    if (!tick.problem.ok()) {
      result.problems.push_back(tick.problem.message());
      if (problem_since < 0) problem_since = SteadySeconds();
    }
    if (model.mode() == sim_vehicle::AutopilotMode::kCompanion && offboard_since < 0) {
      offboard_since = SteadySeconds();
      result.in_offboard = true;
      result.set_mode_sent = wire->set_mode_sent;
    }
    if (offboard_since >= 0 && SteadySeconds() - offboard_since > pilot_switch_after_s &&
        model.mode() == sim_vehicle::AutopilotMode::kCompanion) {
      model.PilotSetsMode(sim_vehicle::AutopilotMode::kPilot, SteadySeconds());
    }
  }
  if (!result.in_offboard) result.set_mode_sent = wire->set_mode_sent;
  result.set_mode_after_offboard = wire->set_mode_sent - result.set_mode_sent;
  result.end = flight.end();
  return result;
}

TEST_F(FlightLoop, AsksForOffboardAgainAfterATemporaryRefusalAndNeverAfterThePilotsSwitch) {
  sim_vehicle::AutopilotModelOptions px4;
  // This PX4 wants 3 s of set-points before OFFBOARD; the companion asks
  // after 1.5 s, so its first request is refused for the time being.
  px4.stream_min_duration_s = 3.0;
  const AskedFlight flight = FlyAskingForOffboard(*video_, route_, px4, false, 15);
  ASSERT_EQ(flight.setup_error, "");
  ASSERT_TRUE(flight.in_offboard) << "not in OFFBOARD after " << flight.set_mode_sent << " requests; the flight "
                                  << FlightEndName(flight.end);
  EXPECT_GE(flight.set_mode_sent, 2) << "accepted at the first request: the refusal was not tested";
  EXPECT_EQ(flight.end, FlightEnd::kPilotTookOver) << FlightEndName(flight.end);
  EXPECT_EQ(flight.set_mode_after_offboard, 0) << "asked for OFFBOARD again after having had it";
  for (const std::string& problem : flight.problems) ADD_FAILURE() << problem;
}

TEST_F(FlightLoop, SaysSoWhenTheAutopilotNeverAnswersTheModeRequest) {
  // The request goes out 1.5 s after the first heartbeat, the re-sends 1 s
  // apart, and silence is told 1 s after the last: about 4.5 s in.
  const AskedFlight flight = FlyAskingForOffboard(*video_, route_, {}, true, 15);
  ASSERT_EQ(flight.setup_error, "");
  EXPECT_FALSE(flight.in_offboard);
  EXPECT_EQ(flight.set_mode_sent, 3) << "the request and its two re-sends, then no more" << flight.Problems();
  ASSERT_EQ(flight.problems.size(), 1u) << "reported once:" << flight.Problems();
  EXPECT_EQ(flight.problems[0], "DO_SET_MODE: no answer to 3 transmissions; retrace does not ask again");
}

}  // namespace
}  // namespace retrace

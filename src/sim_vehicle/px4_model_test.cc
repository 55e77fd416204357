#include "retrace/sim_vehicle/px4_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "retrace/mavlink/messages.h"
#include "retrace/mavlink/vehicle_link.h"

namespace retrace::sim_vehicle {
namespace {

using namespace mavlink;

// Frames as the companion sends them, through the real encoder and parser.
std::vector<Frame> Parse(const std::vector<std::uint8_t>& bytes) {
  Parser parser(FindMessage);
  std::vector<Frame> frames;
  parser.Feed(bytes.data(), bytes.size(), &frames);
  return frames;
}

Frame Setpoint(float vx, float vy, float vz, float yaw_rate, std::uint8_t frame = kFrameBodyNed) {
  SetPositionTargetLocalNed target;
  target.target_system = 1;
  target.target_component = 1;
  target.coordinate_frame = frame;
  target.type_mask = kTypeMaskVelocityYawRate;
  target.vx = vx;
  target.vy = vy;
  target.vz = vz;
  target.yaw_rate = yaw_rate;
  return Parse(Encode(target, {0, 1, 191})).at(0);
}

Frame SetMode(float main_mode) {
  CommandLong command;
  command.target_system = 1;
  command.command = kCmdDoSetMode;
  command.param1 = 1;
  command.param2 = main_mode;
  return Parse(Encode(command, {0, 1, 191})).at(0);
}

// Streams set-points at 10 Hz from t0 for `seconds`, ticking the model.
double Stream(Px4Model* model, double t0, double seconds, float vx = 0) {
  std::vector<std::uint8_t> out;
  double t = t0;
  for (; t < t0 + seconds; t += 0.1) {
    model->OnFrame(Setpoint(vx, 0, 0, 0), t);
    model->Tick(t, {}, &out);
  }
  return t;
}

TEST(Px4Model, RefusesOffboardUntilSetpointsHaveStreamedForASecond) {
  Px4Model model;
  std::vector<std::uint8_t> out;
  model.OnFrame(SetMode(6), 0.0);
  EXPECT_EQ(model.mode(), Px4Mode::kPosition);
  model.Tick(0.0, {}, &out);
  bool rejected = false;
  for (const Frame& frame : Parse(out)) {
    CommandAck ack;
    if (Decode(frame, &ack)) rejected = ack.command == kCmdDoSetMode && ack.result == 1;  // TEMPORARILY_REJECTED
  }
  EXPECT_TRUE(rejected);
  const double t = Stream(&model, 1.0, 1.2);
  model.OnFrame(SetMode(6), t);
  EXPECT_EQ(model.mode(), Px4Mode::kOffboard);
}

TEST(Px4Model, FliesSetpointsOnlyInOffboardAndConvertsFrdToRetraceAxes) {
  Px4Model model;
  double t = Stream(&model, 0, 1.5, 1.0f);
  EXPECT_DOUBLE_EQ(model.Command().forward_mps, 0) << "POSCTL holds: set-points are ignored";
  model.OnFrame(SetMode(6), t);
  // FRD: vy right, vz down, yaw rate clockwise; retrace: right, up, clockwise.
  model.OnFrame(Setpoint(1.0f, 0.5f, 0.2f, static_cast<float>(M_PI / 6)), t);
  const VelocityCommand c = model.Command();
  EXPECT_NEAR(c.forward_mps, 1.0, 1e-6);
  EXPECT_NEAR(c.lateral_mps, 0.5, 1e-6);
  EXPECT_NEAR(c.vertical_mps, -0.2, 1e-6);
  EXPECT_NEAR(c.yaw_rate_dps, 30, 1e-4);
}

TEST(Px4Model, HoldsWhenSetpointsStopInOffboard) {
  Px4Model model;
  double t = Stream(&model, 0, 1.5, 1.0f);
  model.OnFrame(SetMode(6), t);
  t = Stream(&model, t, 2, 1.0f);
  ASSERT_EQ(model.mode(), Px4Mode::kOffboard);
  std::vector<std::uint8_t> out;
  model.Tick(t + 0.7, {}, &out);  // 0.8 s after the last set-point
  EXPECT_EQ(model.mode(), Px4Mode::kOffboard) << "COM_OF_LOSS_T is 1 s";
  model.Tick(t + 1.2, {}, &out);
  EXPECT_EQ(model.mode(), Px4Mode::kHold);
  EXPECT_DOUBLE_EQ(model.Command().forward_mps, 0);
  ASSERT_FALSE(model.events().empty());
  EXPECT_NE(model.events().back().text.find("failsafe"), std::string::npos) << model.events().back().text;
}

TEST(Px4Model, RefusesOtherFramesAndNonFiniteSetpoints) {
  Px4Model model;
  double t = Stream(&model, 0, 1.5, 0.5f);
  model.OnFrame(SetMode(6), t);
  model.OnFrame(Setpoint(2, 0, 0, 0, /*LOCAL_NED*/ 1), t);
  model.OnFrame(Setpoint(NAN, 0, 0, 0), t);
  EXPECT_EQ(model.setpoints_refused(), 2);
  EXPECT_NEAR(model.Command().forward_mps, 0.5, 1e-6);
  model.OnFrame(Setpoint(50, 0, 0, 0), t);
  EXPECT_DOUBLE_EQ(model.Command().forward_mps, Px4ModelOptions{}.max_horizontal_mps) << "clamped";
}

// What the simulated PX4 says, read by retrace's own vehicle telemetry.
TEST(Px4Model, RetraceReadsItsModesHeadingAndHeight) {
  Px4Model model;
  std::vector<std::uint8_t> out;
  model.Tick(0.0, {270, 0, 1.5}, &out);
  VehicleTelemetry telemetry;
  for (const Frame& frame : Parse(out)) telemetry.OnFrame(frame, 0.0);
  VehicleState state = telemetry.State(0.0);
  EXPECT_EQ(state.flavor, AutopilotFlavor::kPx4);
  EXPECT_TRUE(state.armed);
  EXPECT_FALSE(state.in_control_mode);
  EXPECT_EQ(state.mode, "POSCTL");
  ASSERT_TRUE(state.heading_deg && state.height_m);
  EXPECT_NEAR(*state.heading_deg, 270, 0.01);
  EXPECT_NEAR(*state.height_m, 1.5, 0.01);
  EXPECT_EQ(state.height_source, HeightSource::kDistanceSensor);

  model.PilotSetsMode(Px4Mode::kHold, 0.5);
  out.clear();
  model.Tick(1.0, {270, 0, 1.5}, &out);
  for (const Frame& frame : Parse(out)) telemetry.OnFrame(frame, 1.0);
  state = telemetry.State(1.0);
  EXPECT_EQ(state.mode, "AUTO.LOITER");
  EXPECT_EQ(Px4CustomMode(Px4Mode::kOffboard), 6u << 16);
}

Frame Command(std::uint16_t id, float param1, float param7 = 0) {
  CommandLong command;
  command.target_system = 1;
  command.command = id;
  command.param1 = param1;
  command.param7 = param7;
  return Parse(Encode(command, {0, 1, 191})).at(0);
}

// On the ground: a take-off is refused until armed, then climbs at most
// takeoff_climb_mps to its altitude (above mean sea level) and holds; the
// home altitude retrace's link reads back is the one it was given.
TEST(Px4Model, TakesOffOnceArmedAndHoldsAtTheAltitude) {
  Px4ModelOptions options;
  options.start_armed = false;
  options.home_amsl_m = 10;
  Px4Model model(options);
  model.OnFrame(Command(kCmdNavTakeoff, 0, 12), 0.0);
  EXPECT_EQ(model.mode(), Px4Mode::kPosition) << "not armed";
  model.OnFrame(Command(kCmdComponentArmDisarm, 1), 0.1);
  EXPECT_TRUE(model.armed());
  model.OnFrame(Command(kCmdNavTakeoff, 0, 1e30f), 0.15);
  model.OnFrame(Command(kCmdNavTakeoff, 0, 9), 0.15);
  EXPECT_EQ(model.mode(), Px4Mode::kPosition) << "far above the ceiling, or below home: denied";
  model.OnFrame(Command(kCmdNavTakeoff, 0, 12), 0.2);
  EXPECT_EQ(model.mode(), Px4Mode::kTakeoff);
  std::vector<std::uint8_t> out;
  model.Tick(0.3, {0, 0, 0, 10.0}, &out);
  EXPECT_DOUBLE_EQ(model.Command().vertical_mps, options.takeoff_climb_mps);
  model.Tick(1.0, {0, 0, 1.5, 11.5}, &out);
  EXPECT_NEAR(model.Command().vertical_mps, 0.5, 1e-9) << "slowing for the last half metre";
  model.Tick(2.0, {0, 0, 2.0, 12.0}, &out);
  EXPECT_EQ(model.mode(), Px4Mode::kHold);
  EXPECT_DOUBLE_EQ(model.Command().vertical_mps, 0);
  VehicleTelemetry telemetry;
  for (const Frame& frame : Parse(out)) telemetry.OnFrame(frame, 2.0);
  ASSERT_TRUE(telemetry.State(2.0).home_amsl_m.has_value());
  EXPECT_NEAR(*telemetry.State(2.0).home_amsl_m, 10, 0.01);
}

TEST(Px4Model, OptionsAreChecked) {
  Px4ModelOptions options;
  EXPECT_TRUE(options.Check().ok());
  options.offboard_loss_timeout_s = 0;
  EXPECT_FALSE(options.Check().ok());
  options.offboard_loss_timeout_s = NAN;
  EXPECT_FALSE(options.Check().ok());
}

}  // namespace
}  // namespace retrace::sim_vehicle

#include "retrace/sim_vehicle/autopilot_model.h"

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
double Stream(AutopilotModel* model, double t0, double seconds, float vx = 0) {
  std::vector<std::uint8_t> out;
  double t = t0;
  for (; t < t0 + seconds; t += 0.1) {
    model->OnFrame(Setpoint(vx, 0, 0, 0), t);
    model->Tick(t, {}, &out);
  }
  return t;
}

TEST(AutopilotModel, RefusesOffboardUntilSetpointsHaveStreamedForASecond) {
  AutopilotModel model;
  std::vector<std::uint8_t> out;
  model.OnFrame(SetMode(6), 0.0);
  EXPECT_EQ(model.mode(), AutopilotMode::kPilot);
  model.Tick(0.0, {}, &out);
  bool rejected = false;
  for (const Frame& frame : Parse(out)) {
    CommandAck ack;
    if (Decode(frame, &ack)) rejected = ack.command == kCmdDoSetMode && ack.result == 1;  // TEMPORARILY_REJECTED
  }
  EXPECT_TRUE(rejected);
  const double t = Stream(&model, 1.0, 1.2);
  model.OnFrame(SetMode(6), t);
  EXPECT_EQ(model.mode(), AutopilotMode::kCompanion);
}

TEST(AutopilotModel, FliesSetpointsOnlyInOffboardAndConvertsFrdToRetraceAxes) {
  AutopilotModel model;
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

TEST(AutopilotModel, HoldsWhenSetpointsStopInOffboard) {
  AutopilotModel model;
  double t = Stream(&model, 0, 1.5, 1.0f);
  model.OnFrame(SetMode(6), t);
  t = Stream(&model, t, 2, 1.0f);
  ASSERT_EQ(model.mode(), AutopilotMode::kCompanion);
  std::vector<std::uint8_t> out;
  model.Tick(t + 0.7, {}, &out);  // 0.8 s after the last set-point
  EXPECT_EQ(model.mode(), AutopilotMode::kCompanion) << "COM_OF_LOSS_T is 1 s";
  model.Tick(t + 1.2, {}, &out);
  EXPECT_EQ(model.mode(), AutopilotMode::kHold);
  EXPECT_DOUBLE_EQ(model.Command().forward_mps, 0);
  ASSERT_FALSE(model.events().empty());
  EXPECT_NE(model.events().back().text.find("failsafe"), std::string::npos) << model.events().back().text;
}

TEST(AutopilotModel, RefusesOtherFramesAndNonFiniteSetpoints) {
  AutopilotModel model;
  double t = Stream(&model, 0, 1.5, 0.5f);
  model.OnFrame(SetMode(6), t);
  model.OnFrame(Setpoint(2, 0, 0, 0, /*LOCAL_NED*/ 1), t);
  model.OnFrame(Setpoint(NAN, 0, 0, 0), t);
  EXPECT_EQ(model.setpoints_refused(), 2);
  EXPECT_NEAR(model.Command().forward_mps, 0.5, 1e-6);
  model.OnFrame(Setpoint(50, 0, 0, 0), t);
  EXPECT_DOUBLE_EQ(model.Command().forward_mps, AutopilotModelOptions{}.max_horizontal_mps) << "clamped";
}

// One tick of the model, heard by retrace's telemetry; what it sent is left in `out`.
void TickInto(AutopilotModel* model, double t, const AutopilotReadings& readings, VehicleTelemetry* telemetry,
              std::vector<std::uint8_t>* out) {
  out->clear();
  model->Tick(t, readings, out);
  for (const Frame& frame : Parse(*out)) telemetry->OnFrame(frame, t);
}

// What the simulated PX4 says, read by retrace's own vehicle telemetry.
TEST(AutopilotModel, RetraceReadsItsModesHeadingAndHeight) {
  AutopilotModel model;
  std::vector<std::uint8_t> out;
  VehicleTelemetry telemetry;
  TickInto(&model, 0.0, {270, 0, 1.5}, &telemetry, &out);
  VehicleState state = telemetry.State(0.0);
  EXPECT_EQ(state.flavor, AutopilotFlavor::kPx4);
  EXPECT_TRUE(state.armed);
  EXPECT_FALSE(state.in_control_mode);
  EXPECT_EQ(state.mode, "POSCTL");
  ASSERT_TRUE(state.heading_deg && state.height_m);
  EXPECT_NEAR(*state.heading_deg, 270, 0.01);
  EXPECT_NEAR(*state.height_m, 1.5, 0.01);
  EXPECT_EQ(state.height_source, HeightSource::kDistanceSensor);

  model.PilotSetsMode(AutopilotMode::kHold, 0.5);
  TickInto(&model, 1.0, {270, 0, 1.5}, &telemetry, &out);
  state = telemetry.State(1.0);
  EXPECT_EQ(state.mode, "AUTO.LOITER");
  EXPECT_EQ(CustomMode(Firmware::kPx4, AutopilotMode::kCompanion), 6u << 16);
}

// Its velocity estimate goes out as LOCAL_POSITION_NED, which retrace
// turns back into the body's frame by ATTITUDE's yaw; without one, the
// message is not sent (an autopilot with no velocity estimate).
TEST(AutopilotModel, RetraceReadsItsGroundVelocityInTheBodysFrame) {
  AutopilotModel model;
  std::vector<std::uint8_t> out;
  VehicleTelemetry telemetry;
  TickInto(&model, 0.0, {270, 0, 1.5}, &telemetry, &out);
  EXPECT_FALSE(telemetry.State(0.0).forward_speed_mps.has_value());
  AutopilotReadings readings{270, 0, 1.5, 1.5};  // facing west, 1.5 m above home,
  readings.ground_north_mps = 0.25;              // drifting right (north)
  readings.ground_east_mps = -1.0;               // while flying ahead (west)
  for (double t : {0.5, 1.0}) TickInto(&model, t, readings, &telemetry, &out);
  const VehicleState state = telemetry.State(1.0);
  ASSERT_TRUE(state.forward_speed_mps && state.lateral_speed_mps);
  EXPECT_NEAR(*state.forward_speed_mps, 1.0, 1e-3);
  EXPECT_NEAR(*state.lateral_speed_mps, 0.25, 1e-3);
  LocalPositionNed local;
  bool found = false;
  for (const Frame& frame : Parse(out)) found = found || Decode(frame, &local);
  ASSERT_TRUE(found);
  EXPECT_NEAR(local.x, 0.25, 1e-6) << "the velocity, integrated over the two ticks that had it";
  EXPECT_NEAR(local.y, -1.0, 1e-6);
  EXPECT_NEAR(local.z, -1.5, 1e-6) << "NED: up is negative, from home";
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
TEST(AutopilotModel, TakesOffOnceArmedAndHoldsAtTheAltitude) {
  AutopilotModelOptions options;
  options.start_armed = false;
  options.home_amsl_m = 10;
  AutopilotModel model(options);
  model.OnFrame(Command(kCmdNavTakeoff, 0, 12), 0.0);
  EXPECT_EQ(model.mode(), AutopilotMode::kPilot) << "not armed";
  model.OnFrame(Command(kCmdComponentArmDisarm, 1), 0.1);
  EXPECT_TRUE(model.armed());
  model.OnFrame(Command(kCmdNavTakeoff, 0, 1e30f), 0.15);
  model.OnFrame(Command(kCmdNavTakeoff, 0, 9), 0.15);
  EXPECT_EQ(model.mode(), AutopilotMode::kPilot) << "far above the ceiling, or below home: denied";
  model.OnFrame(Command(kCmdNavTakeoff, 0, 12), 0.2);
  EXPECT_EQ(model.mode(), AutopilotMode::kTakeoff);
  std::vector<std::uint8_t> out;
  model.Tick(0.3, {0, 0, 0, 10.0}, &out);
  EXPECT_DOUBLE_EQ(model.Command().vertical_mps, options.takeoff_climb_mps);
  model.Tick(1.0, {0, 0, 1.5, 11.5}, &out);
  EXPECT_NEAR(model.Command().vertical_mps, 0.5, 1e-9) << "slowing for the last half metre";
  model.Tick(2.0, {0, 0, 2.0, 12.0}, &out);
  EXPECT_EQ(model.mode(), AutopilotMode::kHold);
  EXPECT_DOUBLE_EQ(model.Command().vertical_mps, 0);
  VehicleTelemetry telemetry;
  for (const Frame& frame : Parse(out)) telemetry.OnFrame(frame, 2.0);
  ASSERT_TRUE(telemetry.State(2.0).home_amsl_m.has_value());
  EXPECT_NEAR(*telemetry.State(2.0).home_amsl_m, 10, 0.01);
}

AutopilotModelOptions ArduCopterOnTheGround() {
  AutopilotModelOptions options;
  options.firmware = Firmware::kArduCopter;
  options.start_armed = false;
  options.home_amsl_m = 10;
  return options;
}

// ArduCopter takes off only from the ground in GUIDED, armed, to param7
// metres above home; a velocity set-point during the climb replaces the
// take-off, as ModeGuided does, so the companion must wait.
TEST(AutopilotModel, ArduCopterTakesOffInGuidedAndASetpointAbandonsTheClimb) {
  AutopilotModel model(ArduCopterOnTheGround());
  std::vector<std::uint8_t> out;
  model.Tick(0.0, {0, 0, 0, 10.0}, &out);
  model.OnFrame(Command(kCmdComponentArmDisarm, 1), 0.1);
  model.OnFrame(Command(kCmdNavTakeoff, 0, 2), 0.2);
  EXPECT_EQ(model.mode(), AutopilotMode::kPilot) << "not in GUIDED: refused";
  model.OnFrame(SetMode(4), 0.3);
  EXPECT_EQ(model.mode(), AutopilotMode::kCompanion);
  EXPECT_STREQ(model.mode_name(), "GUIDED");
  model.OnFrame(Setpoint(1, 0, 0, 0), 0.35);
  model.Tick(0.4, {0, 0, 0, 10.0}, &out);
  EXPECT_DOUBLE_EQ(model.Command().forward_mps, 0) << "on the ground, no set-point moves it";
  model.OnFrame(Command(kCmdNavTakeoff, 0, NAN), 0.5);
  EXPECT_EQ(model.mode(), AutopilotMode::kCompanion) << "no altitude: refused";
  model.OnFrame(Command(kCmdNavTakeoff, 0, 2), 0.6);
  EXPECT_EQ(model.mode(), AutopilotMode::kTakeoff);
  EXPECT_STREQ(model.mode_name(), "GUIDED") << "the climb is GUIDED's own";
  model.Tick(0.7, {0, 0, 0.5, 10.5}, &out);
  EXPECT_DOUBLE_EQ(model.Command().vertical_mps, 1.0);
  model.Tick(2.6, {0, 0, 2.0, 12.0}, &out);
  EXPECT_EQ(model.mode(), AutopilotMode::kCompanion) << "up: holding in GUIDED";
  EXPECT_FALSE(model.companion_flying()) << "nothing to fly until set-points come";
  EXPECT_EQ(model.takeoffs_abandoned(), 0);

  AutopilotModel hasty(ArduCopterOnTheGround());
  hasty.OnFrame(SetMode(4), 0.0);
  hasty.OnFrame(Command(kCmdComponentArmDisarm, 1), 0.1);
  hasty.Tick(0.2, {0, 0, 0, 10.0}, &out);
  hasty.OnFrame(Command(kCmdNavTakeoff, 0, 2), 0.3);
  hasty.Tick(0.4, {0, 0, 0.4, 10.4}, &out);
  hasty.OnFrame(Setpoint(0, 0, 0, 0), 0.5);
  EXPECT_EQ(hasty.takeoffs_abandoned(), 1);
  hasty.Tick(0.6, {0, 0, 0.5, 10.5}, &out);
  EXPECT_DOUBLE_EQ(hasty.Command().vertical_mps, 0) << "the hover set-point stopped the climb";
}

// In GUIDED, set-points stopping for GUID_TIMEOUT stop the vehicle; it stays
// in GUIDED. Retrace reads the ArduPilot heartbeat as such.
TEST(AutopilotModel, ArduCopterStopsInGuidedWhenSetpointsStop) {
  AutopilotModelOptions options;
  options.firmware = Firmware::kArduCopter;
  options.home_amsl_m = 0;
  AutopilotModel model(options);
  std::vector<std::uint8_t> out;
  model.OnFrame(SetMode(4), 0.0);
  double t = 0.1;
  for (; t < 2; t += 0.1) {
    model.OnFrame(Setpoint(0.8f, 0, 0, 0), t);
    model.Tick(t, {0, 0, 2, 2}, &out);
  }
  EXPECT_TRUE(model.companion_flying());
  EXPECT_NEAR(model.Command().forward_mps, 0.8, 1e-6);
  model.Tick(t + 2.5, {0, 0, 2, 2}, &out);
  EXPECT_TRUE(model.companion_flying()) << "within GUID_TIMEOUT";
  out.clear();
  model.Tick(t + 3.5, {0, 0, 2, 2}, &out);
  EXPECT_FALSE(model.companion_flying());
  EXPECT_EQ(model.mode(), AutopilotMode::kCompanion) << "still GUIDED";
  EXPECT_DOUBLE_EQ(model.Command().forward_mps, 0);
  VehicleTelemetry telemetry;
  for (const Frame& frame : Parse(out)) telemetry.OnFrame(frame, t + 3.5);
  const VehicleState state = telemetry.State(t + 3.5);
  EXPECT_EQ(state.flavor, AutopilotFlavor::kArduPilot);
  EXPECT_TRUE(state.in_control_mode);
  EXPECT_EQ(CustomMode(Firmware::kArduCopter, AutopilotMode::kCompanion), 4u);
}

TEST(AutopilotModel, OptionsAreChecked) {
  AutopilotModelOptions options;
  EXPECT_TRUE(options.Check().ok());
  options.offboard_loss_timeout_s = 0;
  EXPECT_FALSE(options.Check().ok());
  options.offboard_loss_timeout_s = NAN;
  EXPECT_FALSE(options.Check().ok());
}

}  // namespace
}  // namespace retrace::sim_vehicle

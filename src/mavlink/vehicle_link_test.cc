// The vehicle link's rules, on messages an autopilot sends (encoded with
// the codec the golden frames test), and the link itself over loopback UDP
// against a scripted autopilot (the simulator as a full MAVLink vehicle is
// issue 19's part 6).

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "retrace/mavlink/messages.h"
#include "retrace/mavlink/vehicle_link.h"
#include "src/testing/scripted_autopilot.h"

namespace retrace::mavlink {
namespace {

using std::chrono::milliseconds;

constexpr std::uint32_t kPx4Offboard = 6u << 16;
constexpr std::uint32_t kPx4Posctl = 3u << 16;

Frame AsFrame(const std::vector<std::uint8_t>& bytes) {
  Parser parser(FindMessage);
  std::vector<Frame> frames;
  parser.Feed(bytes.data(), bytes.size(), &frames);
  EXPECT_EQ(frames.size(), 1u);
  return frames.empty() ? Frame{} : frames[0];
}

Frame AutopilotHeartbeat(std::uint8_t autopilot, std::uint32_t custom_mode, bool armed, std::uint8_t sysid = 1,
                         std::uint8_t compid = 1, std::uint8_t type = 2) {
  Heartbeat h;
  h.type = type;  // MAV_TYPE_QUADROTOR
  h.autopilot = autopilot;
  h.base_mode = static_cast<std::uint8_t>(kModeFlagCustomModeEnabled | (armed ? kModeFlagSafetyArmed : 0));
  h.custom_mode = custom_mode;
  h.system_status = kMavStateActive;
  return AsFrame(Encode(h, {0, sysid, compid}));
}

template <class M>
Frame From(const M& message, std::uint8_t sysid = 1, std::uint8_t compid = 1) {
  return AsFrame(Encode(message, {0, sysid, compid}));
}

DistanceSensor Range(std::uint16_t cm, std::uint8_t orientation = 25) {
  DistanceSensor range;
  range.min_distance = 10;
  range.max_distance = 1200;
  range.current_distance = cm;
  range.orientation = orientation;
  return range;
}

TEST(VehicleTelemetry, ReadsModeArmingHeadingAndHeightFromTheAutopilotOnly) {
  VehicleTelemetry telemetry;
  EXPECT_FALSE(telemetry.State(0).connected);
  telemetry.OnFrame(AutopilotHeartbeat(8, 0, false, 255, 190, 6), 0.0);  // a ground station
  EXPECT_EQ(telemetry.State(0).target_sysid, 0) << "a GCS heartbeat is not the vehicle";
  telemetry.OnFrame(AutopilotHeartbeat(12, kPx4Offboard, true), 0.0);
  VehicleState s = telemetry.State(0.1);
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.flavor, AutopilotFlavor::kPx4);
  EXPECT_TRUE(s.armed);
  EXPECT_TRUE(s.in_control_mode);
  EXPECT_EQ(s.mode, "OFFBOARD");
  Attitude attitude;
  attitude.yaw = static_cast<float>(-M_PI / 2);  // west
  telemetry.OnFrame(From(attitude), 0.1);
  telemetry.OnFrame(From(attitude, 2, 1), 0.1);  // another vehicle's: ignored
  LocalPositionNed local;
  local.z = -3.0f;  // 3 m up
  telemetry.OnFrame(From(local), 0.1);
  s = telemetry.State(0.2);
  ASSERT_TRUE(s.heading_deg.has_value());
  EXPECT_NEAR(*s.heading_deg, 270, 1e-4);
  ASSERT_TRUE(s.height_m.has_value());
  EXPECT_NEAR(*s.height_m, 3.0, 1e-6);
  EXPECT_EQ(s.height_source, HeightSource::kLocalPosition);
  // A downward range finder outranks the local position; one facing
  // forward, or reading outside its range, is not a height.
  telemetry.OnFrame(From(Range(150, 0)), 0.2);
  telemetry.OnFrame(From(Range(5)), 0.2);
  EXPECT_EQ(telemetry.State(0.2).height_source, HeightSource::kLocalPosition);
  telemetry.OnFrame(From(Range(150)), 0.2);
  s = telemetry.State(0.3);
  EXPECT_EQ(s.height_source, HeightSource::kDistanceSensor);
  EXPECT_NEAR(*s.height_m, 1.5, 1e-9);
  // A forged height is not read; stale readings and a silent autopilot are.
  Altitude forged;
  forged.altitude_relative = std::nanf("");
  telemetry.OnFrame(From(forged), 0.3);
  s = telemetry.State(1.0);
  EXPECT_FALSE(s.heading_deg.has_value()) << "0.9 s old";
  EXPECT_FALSE(s.height_m.has_value());
  EXPECT_TRUE(s.connected);
  EXPECT_FALSE(telemetry.State(1.4).connected) << "nothing heard for 1.1 s";
}

// LOCAL_POSITION_NED's velocity is north and east; the navigator wants it
// ahead and to the right of the vehicle, so it needs a fresh heading too.
TEST(VehicleTelemetry, TurnsTheLocalVelocityIntoTheBodysFrame) {
  VehicleTelemetry telemetry;
  telemetry.OnFrame(AutopilotHeartbeat(12, kPx4Offboard, true), 0.0);
  LocalPositionNed local;
  local.vx = 1.0f;  // north
  local.vy = 2.0f;  // east
  telemetry.OnFrame(From(local), 0.0);
  EXPECT_FALSE(telemetry.State(0.1).forward_speed_mps.has_value()) << "no heading yet";
  Attitude attitude;
  attitude.yaw = static_cast<float>(M_PI / 2);  // facing east: east is ahead, north on the left
  telemetry.OnFrame(From(attitude), 0.1);
  VehicleState s = telemetry.State(0.2);
  ASSERT_TRUE(s.forward_speed_mps && s.lateral_speed_mps);
  EXPECT_NEAR(*s.forward_speed_mps, 2.0, 1e-5);
  EXPECT_NEAR(*s.lateral_speed_mps, -1.0, 1e-5);
  attitude.yaw = static_cast<float>(M_PI);  // facing south
  telemetry.OnFrame(From(attitude), 0.2);
  s = telemetry.State(0.3);
  EXPECT_NEAR(*s.forward_speed_mps, -1.0, 1e-5);
  EXPECT_NEAR(*s.lateral_speed_mps, -2.0, 1e-5);
  // A forged velocity, whole or half, leaves the last good one to go stale.
  LocalPositionNed forged;
  forged.vx = std::nanf("");
  forged.vy = 1.0f;
  telemetry.OnFrame(From(forged), 0.4);
  forged.vx = 1.0f;
  forged.vy = 1e6f;
  telemetry.OnFrame(From(forged), 0.4);
  telemetry.OnFrame(From(attitude), 0.4);
  s = telemetry.State(0.45);
  ASSERT_TRUE(s.forward_speed_mps.has_value());
  EXPECT_NEAR(*s.forward_speed_mps, -1.0, 1e-5) << "still the reading of 0.0 s";
  EXPECT_FALSE(telemetry.State(0.6).forward_speed_mps.has_value()) << "0.6 s old";
  EXPECT_FALSE(telemetry.State(0.6).lateral_speed_mps.has_value());
}

// PX4 and ArduPilot send HEARTBEAT at 1 Hz and ATTITUDE much faster: a late
// heartbeat is not a lost link, a silent autopilot is, and so is one whose
// heartbeats stopped while its other messages go on.
TEST(VehicleTelemetry, OneHertzHeartbeatsWithStreamingTelemetryStayConnected) {
  VehicleTelemetry telemetry;
  Attitude attitude;
  for (int i = 0; i <= 60; ++i) {
    const double t = i * 0.05;
    if (i % 20 == 0) telemetry.OnFrame(AutopilotHeartbeat(12, kPx4Offboard, true), t + (i == 20 ? 0.15 : 0));
    telemetry.OnFrame(From(attitude), t);
    EXPECT_TRUE(telemetry.State(t + 0.04).connected) << "at " << t << " s";
  }
  // The last heartbeat came at 3.0 s; ATTITUDE goes on.
  for (int i = 61; i <= 120; ++i) telemetry.OnFrame(From(attitude), i * 0.05);
  EXPECT_TRUE(telemetry.State(5.4).connected);
  EXPECT_FALSE(telemetry.State(5.6).connected) << "no heartbeat for 2.6 s";
  VehicleLinkOptions options;
  options.heartbeat_timeout_s = 0.5;
  EXPECT_FALSE(options.Check().ok()) << "shorter than the link timeout";
  options = {};
  options.commands.max_transmissions = 0;
  EXPECT_FALSE(options.Check().ok()) << "the command protocol's options are checked too";
}

TEST(VehicleTelemetry, KnowsArduCopterGuided) {
  VehicleTelemetry telemetry;
  telemetry.OnFrame(AutopilotHeartbeat(3, 4, true), 0.0);
  const VehicleState s = telemetry.State(0);
  EXPECT_EQ(s.flavor, AutopilotFlavor::kArduPilot);
  EXPECT_TRUE(s.in_control_mode);
  EXPECT_EQ(s.mode, "GUIDED");
  telemetry.OnFrame(AutopilotHeartbeat(3, 5, true), 0.1);
  EXPECT_FALSE(telemetry.State(0.1).in_control_mode);
  EXPECT_EQ(telemetry.State(0.1).mode, "LOITER");
}

// EXTENDED_SYS_STATE's landed state: what --takeoff waits for; a value
// beyond MAV_LANDED_STATE's is not taken.
TEST(VehicleTelemetry, ReadsTheLandedState) {
  VehicleTelemetry telemetry;
  telemetry.OnFrame(AutopilotHeartbeat(3, 4, true), 0.0);
  EXPECT_FALSE(telemetry.State(0).landed_state.has_value()) << "not heard yet";
  ExtendedSysState extended;
  extended.landed_state = kLandedTakeoff;
  telemetry.OnFrame(From(extended), 0.1);
  EXPECT_EQ(telemetry.State(0.1).landed_state, kLandedTakeoff);
  extended.landed_state = 200;
  telemetry.OnFrame(From(extended), 0.2);
  EXPECT_EQ(telemetry.State(0.2).landed_state, kLandedTakeoff) << "a forged state is ignored";
  extended.landed_state = kLandedInAir;
  telemetry.OnFrame(From(extended), 0.3);
  EXPECT_EQ(telemetry.State(0.3).landed_state, kLandedInAir);
}

VehicleState Flying(AutopilotFlavor flavor = AutopilotFlavor::kPx4) {
  VehicleState s;
  s.connected = true;
  s.last_heartbeat_s = 0;
  s.flavor = flavor;
  s.armed = true;
  s.in_control_mode = true;
  s.mode = flavor == AutopilotFlavor::kPx4 ? "OFFBOARD" : "GUIDED";
  s.heading_deg = 90;
  s.height_m = 1.5;
  return s;
}

TEST(ControlGate, CommandsOnlyArmedInTheControlModeAndStopsForGoodWhenThePilotTakesOver) {
  ControlGate gate;
  VehicleState s;
  EXPECT_EQ(gate.Decide({s}).action, GateAction::kSilent) << "nothing heard";
  s = Flying();
  s.armed = false;
  EXPECT_EQ(gate.Decide({s}).action, GateAction::kSilent);
  s.armed = true;
  s.in_control_mode = false;
  s.mode = "POSCTL";
  const GateDecision waiting = gate.Decide({s});
  EXPECT_EQ(waiting.action, GateAction::kHover) << "PX4 needs set-points streaming before OFFBOARD";
  EXPECT_NE(waiting.reason.find("waiting for OFFBOARD"), std::string::npos) << waiting.reason;
  VehicleState ardu = Flying(AutopilotFlavor::kArduPilot);
  ardu.in_control_mode = false;
  EXPECT_EQ(ControlGate().Decide({ardu}).action, GateAction::kSilent);

  s = Flying();
  EXPECT_EQ(gate.Decide({s}).action, GateAction::kCommand);
  EXPECT_EQ(gate.Decide({s, 0.6}).action, GateAction::kHover) << "camera silent for 0.6 s";
  EXPECT_EQ(gate.Decide({s, 0.4}).action, GateAction::kCommand) << "a frame late: still flying";
  VehicleState no_height = s;
  no_height.height_m.reset();
  EXPECT_EQ(gate.Decide({no_height}).action, GateAction::kHover);
  VehicleState silent = s;
  silent.connected = false;
  EXPECT_EQ(gate.Decide({silent}).action, GateAction::kHover) << "link lost after control: hover, and say so";

  s.in_control_mode = false;
  s.mode = "POSCTL";
  const GateDecision took = gate.Decide({s});
  EXPECT_EQ(took.action, GateAction::kSilent);
  EXPECT_NE(took.reason.find("pilot took over"), std::string::npos) << took.reason;
  EXPECT_TRUE(gate.pilot_took_over());
  EXPECT_EQ(gate.Decide({Flying()}).action, GateAction::kSilent) << "back in OFFBOARD is not a new flight";
}

// Frames the scripted autopilot received, within about a second.
std::vector<Frame> Received(Transport& autopilot, Parser* parser, std::size_t want) {
  std::vector<Frame> frames;
  for (int i = 0; i < 20 && frames.size() < want; ++i) {
    std::vector<std::uint8_t> bytes;
    EXPECT_TRUE(autopilot.Receive(&bytes, milliseconds(50)).ok());
    parser->Feed(bytes.data(), bytes.size(), &frames);
  }
  return frames;
}

TEST(VehicleLink, SpeaksToAnAutopilotOverUdp) {
  const std::string port = std::to_string(testing::FreeLoopbackUdpPort());
  std::unique_ptr<Transport> autopilot, companion;
  ASSERT_TRUE(OpenTransport("udpin://127.0.0.1:" + port, &autopilot).ok());
  ASSERT_TRUE(OpenTransport("udpout://127.0.0.1:" + port, &companion).ok());
  VehicleLink link(std::move(companion));
  ASSERT_TRUE(link.Poll(0.0, milliseconds(0)).ok());
  Parser parser(FindMessage);
  std::vector<Frame> frames = Received(*autopilot, &parser, 1);
  ASSERT_EQ(frames.size(), 1u);
  Heartbeat heartbeat;
  ASSERT_TRUE(Decode(frames[0], &heartbeat));
  EXPECT_EQ(heartbeat.type, kMavTypeOnboardController);
  EXPECT_EQ(frames[0].header.compid, 191);
  EXPECT_EQ(link.SendVelocity({}, 0.0).code(), StatusCode::kFailedPrecondition) << "no autopilot heard yet";

  Heartbeat px4;
  px4.type = 2;
  px4.autopilot = 12;
  px4.base_mode = kModeFlagSafetyArmed | kModeFlagCustomModeEnabled;
  px4.custom_mode = kPx4Posctl;
  for (const auto& bytes : {Encode(px4, {0, 1, 1}), Encode(Range(180), {1, 1, 1})}) {
    ASSERT_TRUE(autopilot->Send(bytes.data(), bytes.size()).ok());
  }
  for (int i = 0; i < 20 && link.State(0.1).height_source != HeightSource::kDistanceSensor; ++i) {
    ASSERT_TRUE(link.Poll(0.1, milliseconds(50)).ok());
  }
  VehicleState state = link.State(0.1);
  EXPECT_TRUE(state.connected);
  EXPECT_EQ(state.mode, "POSCTL");
  EXPECT_NEAR(state.height_m.value_or(0), 1.8, 1e-9);

  ASSERT_TRUE(link.SendVelocity({1.0, -0.25, 0.5, 10.0}, 0.2).ok());
  ASSERT_TRUE(link.RequestControlMode(0.2).ok());
  frames = Received(*autopilot, &parser, 2);
  ASSERT_EQ(frames.size(), 2u);
  SetPositionTargetLocalNed target;
  ASSERT_TRUE(Decode(frames[0], &target));
  EXPECT_EQ(target.coordinate_frame, kFrameBodyNed);
  EXPECT_EQ(target.type_mask, kTypeMaskVelocityYawRate);
  EXPECT_EQ(target.target_system, 1);
  EXPECT_EQ(target.target_component, 1);
  EXPECT_FLOAT_EQ(target.vx, 1.0f);
  EXPECT_FLOAT_EQ(target.vy, -0.25f);
  EXPECT_FLOAT_EQ(target.vz, -0.5f) << "up is negative z in NED";
  EXPECT_NEAR(target.yaw_rate, 10.0 * M_PI / 180, 1e-6);
  CommandLong command;
  ASSERT_TRUE(Decode(frames[1], &command));
  EXPECT_EQ(command.command, kCmdDoSetMode);
  EXPECT_FLOAT_EQ(command.param1, 1);
  EXPECT_FLOAT_EQ(command.param2, 6) << "PX4's OFFBOARD main mode";
  EXPECT_EQ(link.SendVelocity({std::nan(""), 0, 0, 0}, 0.3).code(), StatusCode::kInvalidArgument);

  // PX4's take-off altitude is above mean sea level: home's (alt -
  // relative_alt of GLOBAL_POSITION_INT) plus the height; NaN before home
  // is known (PX4 then uses its MIS_TAKEOFF_ALT).
  ASSERT_TRUE(link.RequestTakeoff(2.0, 0.3).ok());
  GlobalPositionInt global;
  global.alt = 105000;
  global.relative_alt = 5000;
  const auto bytes = Encode(global, {2, 1, 1});
  ASSERT_TRUE(autopilot->Send(bytes.data(), bytes.size()).ok());
  for (int i = 0; i < 20 && !link.State(0.4).home_amsl_m; ++i) ASSERT_TRUE(link.Poll(0.4, milliseconds(50)).ok());
  ASSERT_TRUE(link.RequestTakeoff(2.0, 0.4).ok());
  EXPECT_EQ(link.RequestTakeoff(NAN, 0.4).code(), StatusCode::kInvalidArgument);
  frames = Received(*autopilot, &parser, 2);
  ASSERT_EQ(frames.size(), 2u);
  ASSERT_TRUE(Decode(frames[0], &command));
  EXPECT_EQ(command.command, kCmdNavTakeoff);
  EXPECT_TRUE(std::isnan(command.param7));
  ASSERT_TRUE(Decode(frames[1], &command));
  EXPECT_FLOAT_EQ(command.param7, 102.0f) << "home at 100 m AMSL, 2 m above it";
}

// A link in memory: what the companion sends is kept, what the test puts
// in `inbox` is what it receives.
class MemoryTransport final : public Transport {
 public:
  Status Send(const std::uint8_t* bytes, std::size_t size) override {
    sent.insert(sent.end(), bytes, bytes + size);
    return Status::Ok();
  }
  Status Receive(std::vector<std::uint8_t>* bytes, std::chrono::milliseconds) override {
    bytes->insert(bytes->end(), inbox.begin(), inbox.end());
    inbox.clear();
    return Status::Ok();
  }
  std::string Describe() const override { return "memory"; }
  template <class M>
  void Put(const M& message, std::uint8_t sysid = 1, std::uint8_t compid = 1) {
    const std::vector<std::uint8_t> bytes = Encode(message, {0, sysid, compid});
    inbox.insert(inbox.end(), bytes.begin(), bytes.end());
  }
  // The COMMAND_LONGs sent since the last call.
  std::vector<CommandLong> TakeCommands() {
    Parser parser(FindMessage);
    std::vector<Frame> frames;
    parser.Feed(sent.data(), sent.size(), &frames);
    sent.clear();
    std::vector<CommandLong> commands;
    for (const Frame& frame : frames) {
      CommandLong command;
      if (Decode(frame, &command)) commands.push_back(command);
    }
    return commands;
  }
  std::vector<std::uint8_t> sent, inbox;
};

CommandAck AckFor(std::uint16_t command, std::uint8_t result, std::uint8_t target_system = 1,
                  std::uint8_t target_component = 191) {
  CommandAck ack;
  ack.command = command;
  ack.result = result;
  ack.target_system = target_system;
  ack.target_component = target_component;
  return ack;
}

TEST(VehicleLink, ResendsACommandUntilTheAutopilotAnswersAndHearsOnlyItsAnswers) {
  auto owned = std::make_unique<MemoryTransport>();
  MemoryTransport* wire = owned.get();
  VehicleLink link(std::move(owned));
  Heartbeat px4;
  px4.type = 2;
  px4.autopilot = 12;
  px4.base_mode = kModeFlagSafetyArmed | kModeFlagCustomModeEnabled;
  px4.custom_mode = kPx4Posctl;
  wire->Put(px4);
  ASSERT_TRUE(link.Poll(0.0, milliseconds(0)).ok());
  ASSERT_TRUE(link.RequestControlMode(0.0).ok());
  std::vector<CommandLong> sent = wire->TakeCommands();
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].confirmation, 0);
  // No answer within the ack timeout: the same command again, confirmation 1.
  wire->Put(px4);
  ASSERT_TRUE(link.Poll(1.1, milliseconds(0)).ok());
  sent = wire->TakeCommands();
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].command, kCmdDoSetMode);
  EXPECT_EQ(sent[0].confirmation, 1);
  EXPECT_FLOAT_EQ(sent[0].param2, 6);
  // Answers that are not the vehicle's to this companion change nothing:
  // another vehicle's, a ground station's, and one addressed to another
  // component.
  wire->Put(AckFor(kCmdDoSetMode, kMavResultAccepted), 2, 1);
  wire->Put(AckFor(kCmdDoSetMode, kMavResultAccepted), 255, 190);
  wire->Put(AckFor(kCmdDoSetMode, kMavResultAccepted, 1, 190));
  ASSERT_TRUE(link.Poll(1.2, milliseconds(0)).ok());
  EXPECT_EQ(link.Command(kCmdDoSetMode).outcome, CommandOutcome::kWaiting);
  wire->Put(AckFor(kCmdDoSetMode, kMavResultTemporarilyRejected));
  ASSERT_TRUE(link.Poll(1.3, milliseconds(0)).ok());
  EXPECT_EQ(link.Command(kCmdDoSetMode).outcome, CommandOutcome::kTemporarilyRejected);
  wire->Put(px4);
  ASSERT_TRUE(link.Poll(5.0, milliseconds(0)).ok());
  EXPECT_TRUE(wire->TakeCommands().empty()) << "an answered command is not re-sent";
  // An ack without its extensions (target 0) is the vehicle's answer too.
  ASSERT_TRUE(link.RequestArm(5.0).ok());
  wire->Put(AckFor(kCmdComponentArmDisarm, kMavResultAccepted, 0, 0));
  ASSERT_TRUE(link.Poll(5.1, milliseconds(0)).ok());
  EXPECT_EQ(link.Command(kCmdComponentArmDisarm).outcome, CommandOutcome::kAccepted);
  EXPECT_EQ(wire->TakeCommands().size(), 1u);
  // Silence to every transmission is told apart from a refusal.
  ASSERT_TRUE(link.RequestTakeoff(2.0, 5.0).ok());
  for (double t = 5.5; t < 9.0; t += 0.5) {
    wire->Put(px4);
    ASSERT_TRUE(link.Poll(t, milliseconds(0)).ok());
  }
  EXPECT_EQ(wire->TakeCommands().size(), 3u) << "the request and its two re-sends";
  EXPECT_EQ(link.Command(kCmdNavTakeoff).outcome, CommandOutcome::kNoAnswer);
}

}  // namespace
}  // namespace retrace::mavlink

#include <cmath>

#include "retrace/mavlink/autopilot_modes.h"
#include "retrace/mavlink/messages.h"
#include "retrace/mavlink/vehicle_link.h"

namespace retrace::mavlink {

VehicleLink::VehicleLink(std::unique_ptr<Transport> transport, const VehicleLinkOptions& options)
    : transport_(std::move(transport)),
      options_(options),
      parser_(FindMessage),
      telemetry_(options),
      commands_(options.commands) {}

FrameHeader VehicleLink::NextHeader() { return {seq_++, options_.sysid, options_.compid}; }  // wraps at 255

Status VehicleLink::SendFrame(const std::vector<std::uint8_t>& frame) {
  return transport_->Send(frame.data(), frame.size());
}

Status VehicleLink::Poll(double now_s, std::chrono::milliseconds timeout) {
  if (start_s_ < 0) start_s_ = now_s;
  if (now_s - last_heartbeat_sent_s_ >= options_.heartbeat_period_s) {
    Heartbeat heartbeat;
    heartbeat.type = kMavTypeOnboardController;
    heartbeat.autopilot = kMavAutopilotInvalid;
    heartbeat.system_status = kMavStateActive;
    const Status sent = SendFrame(Encode(heartbeat, NextHeader()));
    // A udpin link has no one to send to until the autopilot speaks.
    if (!sent.ok() && sent.code() != StatusCode::kFailedPrecondition) return sent;
    if (sent.ok()) last_heartbeat_sent_s_ = now_s;
  }
  std::vector<std::uint8_t> bytes;
  Status status = transport_->Receive(&bytes, timeout);
  if (!status.ok()) return status;
  std::vector<Frame> frames;
  parser_.Feed(bytes.data(), bytes.size(), &frames);
  for (const Frame& frame : frames) telemetry_.OnFrame(frame, now_s);
  return RunCommandProtocol(frames, now_s);
}

Status VehicleLink::RunCommandProtocol(const std::vector<Frame>& frames, double now_s) {
  const VehicleState state = telemetry_.State(now_s);
  for (const Frame& frame : frames) {
    CommandAck ack;
    // Only the vehicle's answers, and only to this companion (an ack sent
    // without its extensions addresses no one in particular).
    if (state.target_sysid == 0 || frame.header.sysid != state.target_sysid ||
        frame.header.compid != state.target_compid || !Decode(frame, &ack)) {
      continue;
    }
    const bool to_us = (ack.target_system == 0 || ack.target_system == options_.sysid) &&
                       (ack.target_component == 0 || ack.target_component == options_.compid);
    if (to_us) commands_.OnAck(ack, now_s);
  }
  for (const CommandLong& command : commands_.Resends(now_s)) {
    const Status sent = SendFrame(Encode(command, NextHeader()));
    if (!sent.ok()) return sent;
  }
  return Status::Ok();
}

Status VehicleLink::SendVelocity(const VelocityCommand& command, double now_s) {
  const VehicleState state = telemetry_.State(now_s);
  if (state.target_sysid == 0) return Status::FailedPrecondition("no autopilot heard yet: no one to command");
  for (double v : {command.forward_mps, command.lateral_mps, command.vertical_mps, command.yaw_rate_dps}) {
    if (!std::isfinite(v)) return Status::InvalidArgument("velocity set-point is not finite; not sent");
  }
  SetPositionTargetLocalNed target;
  target.time_boot_ms = static_cast<std::uint32_t>(std::max(0.0, now_s - start_s_) * 1000);
  target.target_system = state.target_sysid;
  target.target_component = state.target_compid;
  target.coordinate_frame = kFrameBodyNed;
  target.type_mask = kTypeMaskVelocityYawRate;
  // Body FRD: x forward, y right, z down; yaw rate positive turns the nose
  // right, as retrace's compass-clockwise yaw rate does.
  target.vx = static_cast<float>(command.forward_mps);
  target.vy = static_cast<float>(command.lateral_mps);
  target.vz = static_cast<float>(-command.vertical_mps);
  target.yaw_rate = static_cast<float>(command.yaw_rate_dps * M_PI / 180.0);
  Status status = SendFrame(Encode(target, NextHeader()));
  if (status.ok()) last_setpoint_s_ = now_s;
  return status;
}

Status VehicleLink::SendCommandLong(std::uint16_t command, float param1, float param2, float param3, double now_s,
                                    float param7) {
  const VehicleState state = telemetry_.State(now_s);
  if (state.target_sysid == 0) return Status::FailedPrecondition("no autopilot heard yet: no one to command");
  CommandLong message;
  message.target_system = state.target_sysid;
  message.target_component = state.target_compid;
  message.command = command;
  message.param1 = param1;
  message.param2 = param2;
  message.param3 = param3;
  message.param7 = param7;
  return SendFrame(Encode(commands_.Start(message, now_s), NextHeader()));
}

Status VehicleLink::RequestControlMode(double now_s) {
  const VehicleState state = telemetry_.State(now_s);
  // DO_SET_MODE with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED: param2 is PX4's
  // main mode, or ArduCopter's whole mode number.
  if (state.flavor == AutopilotFlavor::kPx4) {
    return SendCommandLong(kCmdDoSetMode, kModeFlagCustomModeEnabled, kPx4MainOffboard, 0, now_s);
  }
  if (state.flavor == AutopilotFlavor::kArduPilot) {
    return SendCommandLong(kCmdDoSetMode, kModeFlagCustomModeEnabled, kCopterGuided, 0, now_s);
  }
  return Status::FailedPrecondition("cannot set the mode of an autopilot that is neither PX4 nor ArduPilot (" +
                                    std::string(AutopilotFlavorName(state.flavor)) + ")");
}

Status VehicleLink::RequestArm(double now_s) { return SendCommandLong(kCmdComponentArmDisarm, 1, 0, 0, now_s); }

Status VehicleLink::RequestTakeoff(double height_m, double now_s) {
  if (!(height_m > 0 && height_m < 1000)) return Status::InvalidArgument("take-off height must be in (0, 1000) m");
  const VehicleState state = telemetry_.State(now_s);
  // MAV_CMD_NAV_TAKEOFF's param7 (common.xml): ArduCopter reads it
  // relative to home; PX4 as an altitude above mean sea level.
  double param7 = height_m;
  if (state.flavor == AutopilotFlavor::kPx4) param7 = state.home_amsl_m ? *state.home_amsl_m + height_m : NAN;
  return SendCommandLong(kCmdNavTakeoff, 0, 0, 0, now_s, static_cast<float>(param7));
}

}  // namespace retrace::mavlink

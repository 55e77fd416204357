#include "retrace/fly/flight.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "retrace/mavlink/messages.h"

namespace retrace {
namespace {

using mavlink::GateAction;
using mavlink::GateDecision;
using mavlink::VehicleState;

// PX4 accepts OFFBOARD after set-points have streamed for over a second
// (PX4 user guide, "Offboard Mode"): a --set-mode request waits this long.
constexpr double kStreamBeforeModeS = 1.5;
// A temporary refusal (MAV_RESULT_TEMPORARILY_REJECTED) invites asking
// again; once a second keeps the autopilot's log readable.
constexpr double kReaskAfterS = 1.0;

}  // namespace

const char* FlightEndName(FlightEnd end) {
  switch (end) {
    case FlightEnd::kRunning: return "running";
    case FlightEnd::kRouteFinished: return "route finished";
    case FlightEnd::kStopped: return "stopped";
    case FlightEnd::kPilotTookOver: return "pilot took over";
    case FlightEnd::kCameraEnded: return "camera ended";
  }
  return "?";
}

Status FlightOptions::Check() const {
  Status status = gate.Check();
  if (!status.ok()) return status;
  if (!(hover_after_stop_s >= 0 && hover_after_stop_s <= 60)) {
    return Status::InvalidArgument("flight: hover_after_stop_s must be in [0, 60]");
  }
  if (!(takeoff_height_m == 0 || (takeoff_height_m >= 0.5 && takeoff_height_m <= 100))) {
    return Status::InvalidArgument("flight: takeoff_height_m must be 0 (none) or 0.5 to 100 m");
  }
  if (!(takeoff_tolerance_m > 0 && takeoff_tolerance_m < 5)) {
    return Status::InvalidArgument("flight: takeoff_tolerance_m must be in (0, 5) m");
  }
  if (!(takeoff_timeout_s >= 5 && takeoff_timeout_s <= 600)) {
    return Status::InvalidArgument("flight: takeoff_timeout_s must be in [5, 600] s");
  }
  if (!(min_setpoint_rate_hz >= 2 && min_setpoint_rate_hz <= 1000)) {
    return Status::InvalidArgument("flight: min_setpoint_rate_hz must be in [2, 1000]");
  }
  return Status::Ok();
}

Flight::Flight(Navigator* navigator, mavlink::VehicleLink* link, CameraSource* camera, const FlightOptions& options)
    : navigator_(navigator), link_(link), camera_(camera), options_(options), gate_(options.gate) {}

FlightTick Flight::Step(std::chrono::milliseconds frame_wait) {
  FlightTick tick;
  if (end_ != FlightEnd::kRunning) return tick;
  tick.now_s = SteadySeconds();
  const Status polled = link_->Poll(tick.now_s, std::chrono::milliseconds(0));
  if (!polled.ok()) tick.problem = polled;
  tick.vehicle = link_->State(tick.now_s);
  FeedTelemetry(tick.vehicle, tick.now_s);
  AskForControl(tick.vehicle, tick.now_s, &tick);
  if (!hover_until_s_) TakeFrame(frame_wait, &tick);
  Send(&tick);
  if (hover_until_s_ && SteadySeconds() >= *hover_until_s_) {
    end_ = pending_end_;
    end_reason_ = pending_reason_;
  }
  return tick;
}

void Flight::RequestStop() { Finish(FlightEnd::kStopped, "stopped by the user", SteadySeconds()); }

void Flight::Finish(FlightEnd end, const std::string& reason, double now_s) {
  if (hover_until_s_) return;  // the first reason to stop is the one reported
  hover_until_s_ = now_s + options_.hover_after_stop_s;
  pending_end_ = end;
  pending_reason_ = reason;
}

void Flight::FeedTelemetry(const VehicleState& vehicle, double now_s) {
  if (vehicle.heading_deg) navigator_->OnHeading(*vehicle.heading_deg, now_s);
  if (vehicle.height_m) navigator_->OnAltitude(*vehicle.height_m, now_s);
  if (vehicle.forward_speed_mps && vehicle.lateral_speed_mps) {
    navigator_->OnGroundVelocity(*vehicle.forward_speed_mps, *vehicle.lateral_speed_mps, now_s);
  }
}

bool Flight::TakeOff(const VehicleState& vehicle, double now_s, FlightTick* tick) {
  if (options_.takeoff_height_m <= 0 || airborne_) return false;
  if (takeoff_since_s_ < 0) takeoff_since_s_ = now_s;
  if (now_s - takeoff_since_s_ > options_.takeoff_timeout_s) {
    Finish(FlightEnd::kStopped,
           "the take-off did not reach " + std::to_string(options_.takeoff_height_m) + " m within " +
               std::to_string(static_cast<int>(options_.takeoff_timeout_s)) + " s (now " + vehicle.mode +
               (vehicle.armed ? ", armed" : ", disarmed") + ")",
           now_s);
    return true;
  }
  const mavlink::CommandState takeoff = link_->Command(mavlink::kCmdNavTakeoff);
  if (takeoff.outcome == mavlink::CommandOutcome::kRefused || takeoff.outcome == mavlink::CommandOutcome::kNoAnswer) {
    Finish(FlightEnd::kStopped, "no take-off: " + takeoff.Describe(mavlink::kCmdNavTakeoff), now_s);
    return true;
  }
  if (!vehicle.height_m) return true;
  // Up: at the height, and, where the autopilot says so, its take-off done
  // (a set-point while ArduCopter still climbs would end its climb there).
  const bool climbing = vehicle.landed_state && *vehicle.landed_state != mavlink::kLandedInAir;
  if (vehicle.armed && !climbing && *vehicle.height_m >= options_.takeoff_height_m - options_.takeoff_tolerance_m) {
    airborne_ = true;  // also when it was in the air already
    return false;
  }
  // ArduCopter takes off only in GUIDED (its "Copter Commands in Guided
  // Mode"); PX4 from any mode, into AUTO.TAKEOFF.
  if (vehicle.flavor == mavlink::AutopilotFlavor::kArduPilot && !vehicle.in_control_mode) {
    AskForControlMode(now_s, tick);
    return true;
  }
  if (!vehicle.armed) return true;  // arming is asked for in AskForControl
  if (MayAsk(mavlink::kCmdNavTakeoff, now_s, tick)) (void)link_->RequestTakeoff(options_.takeoff_height_m, now_s);
  return true;
}

void Flight::AskForControl(const VehicleState& vehicle, double now_s, FlightTick* tick) {
  if (!vehicle.connected || navigator_->mode() != NavigatorMode::kRepeating) return;
  was_armed_ = was_armed_ || vehicle.armed;
  had_control_mode_ = had_control_mode_ || vehicle.in_control_mode;
  // A take-off needs the motors: --takeoff arms as --arm does.
  if ((options_.arm || options_.takeoff_height_m > 0) && !was_armed_ &&
      MayAsk(mavlink::kCmdComponentArmDisarm, now_s, tick)) {
    (void)link_->RequestArm(now_s);  // the autopilot's answer shows in its next heartbeat
  }
  if (TakeOff(vehicle, now_s, tick)) {
    armed_waiting_since_s_ = -1;
    return;
  }
  if (!vehicle.armed || vehicle.in_control_mode) {
    armed_waiting_since_s_ = -1;
    return;
  }
  if (armed_waiting_since_s_ < 0) armed_waiting_since_s_ = now_s;
  if (options_.set_mode && now_s - armed_waiting_since_s_ >= kStreamBeforeModeS) AskForControlMode(now_s, tick);
}

void Flight::AskForControlMode(double now_s, FlightTick* tick) {
  if (!had_control_mode_ && MayAsk(mavlink::kCmdDoSetMode, now_s, tick)) (void)link_->RequestControlMode(now_s);
}

bool Flight::MayAsk(std::uint16_t command, double now_s, FlightTick* tick) {
  const mavlink::CommandState state = link_->Command(command);
  switch (state.outcome) {
    case mavlink::CommandOutcome::kNotSent: return true;
    case mavlink::CommandOutcome::kTemporarilyRejected: return now_s - state.changed_s >= kReaskAfterS;
    case mavlink::CommandOutcome::kRefused:
    case mavlink::CommandOutcome::kNoAnswer:
      // One line for the log, not one per turn; a turn that already has a
      // problem to report leaves it to the next.
      if (tick->problem.ok() && reported_refusals_.insert(command).second) {
        tick->problem = Status::FailedPrecondition(state.Describe(command) + "; retrace does not ask again");
      }
      return false;
    case mavlink::CommandOutcome::kWaiting:
    case mavlink::CommandOutcome::kInProgress:
    case mavlink::CommandOutcome::kAccepted: break;
  }
  return false;
}

void Flight::TakeFrame(std::chrono::milliseconds frame_wait, FlightTick* tick) {
  CameraFrame frame;
  const Status status = camera_->Next(&frame, frame_wait);
  if (status.code() == StatusCode::kFailedPrecondition) {
    Finish(FlightEnd::kCameraEnded, status.message(), SteadySeconds());
    return;
  }
  if (!status.ok()) return;  // no frame this turn
  last_frame_s_ = frame.stamp_s;
  // What the camera sees on the ground and climbing is no part of the
  // route (and would be taken for it by a global localization): the
  // navigator starts on the first frame at take-off height.
  if (options_.takeoff_height_m > 0 && !airborne_) return;
  tick->frame = true;
  tick->frame_number = frame.number;
  tick->result = navigator_->OnFrame(frame.image, frame.stamp_s);
  const FrameResult& result = tick->result;
  if (result.mode != NavigatorMode::kRepeating) return;
  // A refused frame's command is already the navigator's hover, and so is
  // a lost one's after NavigatorOptions::hover_when_lost_s.
  last_command_ = result.has_command ? result.command : VelocityCommand{};
  navigator_hovering_lost_s_ = result.hovering_lost ? result.lost_for_s : 0;
  if (result.state == RepeatState::kFinished)
    Finish(FlightEnd::kRouteFinished, "reached the route's end", frame.stamp_s);
}

GateDecision Flight::Decide(const VehicleState& vehicle, double now_s) {
  if (navigator_->mode() != NavigatorMode::kRepeating) return {GateAction::kSilent, "teaching: the pilot flies"};
  if (options_.takeoff_height_m > 0 && !airborne_ && !hover_until_s_) {
    // The gate is not asked: in GUIDED and armed it would take control and
    // send hover, which would end ArduCopter's climb.
    char height[32];
    std::snprintf(height, sizeof height, "%.1f", options_.takeoff_height_m);
    return {GateAction::kSilent, std::string("taking off: the autopilot climbs to ") + height + " m"};
  }
  mavlink::GateInputs inputs;
  inputs.vehicle = vehicle;
  inputs.camera_age_s = last_frame_s_ < 0 ? 1e9 : std::max(0.0, now_s - last_frame_s_);
  GateDecision decision = gate_.Decide(inputs);
  if (decision.action == GateAction::kCommand && navigator_hovering_lost_s_ > 0) {
    char lost[96];
    std::snprintf(lost, sizeof lost, "lost for %.1f s: the navigator hovers while it searches the route",
                  navigator_hovering_lost_s_);
    decision.reason = lost;  // the command sent is that hover
  }
  if (gate_.pilot_took_over()) {
    // No hover of retrace's after a takeover: the pilot flies now.
    hover_until_s_ = now_s;
    pending_end_ = FlightEnd::kPilotTookOver;
    pending_reason_ = decision.reason;
  } else if (hover_until_s_ && decision.action != GateAction::kSilent) {
    decision = {GateAction::kHover, pending_reason_ + ": hovering before retrace stops sending"};
  }
  return decision;
}

void Flight::Send(FlightTick* tick) {
  const double now_s = SteadySeconds();
  tick->gate = Decide(tick->vehicle, now_s);
  if (tick->gate.action == GateAction::kSilent) return;
  // Every frame's command goes out; between frames the last one is sent
  // again so the autopilot never sees fewer than min_setpoint_rate_hz.
  const bool due = tick->frame || link_->last_setpoint_s() < 0 ||
                   now_s - link_->last_setpoint_s() >= 1.0 / options_.min_setpoint_rate_hz;
  if (!due) return;
  const VelocityCommand command = tick->gate.action == GateAction::kCommand ? last_command_ : VelocityCommand{};
  const Status sent = link_->SendVelocity(command, now_s);
  if (!sent.ok()) {
    tick->problem = sent;
    return;
  }
  tick->sent = true;
  tick->sent_command = command;
}

}  // namespace retrace

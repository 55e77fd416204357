#include <cmath>
#include <cstdio>

#include "retrace/mavlink/vehicle_link.h"

namespace retrace::mavlink {
namespace {

std::string Seconds(double s, int decimals) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f s", decimals, s);
  return text;
}

}  // namespace

Status ControlGateOptions::Check() const {
  if (!(camera_timeout_s > 0 && std::isfinite(camera_timeout_s))) {
    return Status::InvalidArgument("control gate: camera_timeout_s must be > 0");
  }
  return Status::Ok();
}

GateDecision ControlGate::Decide(const GateInputs& inputs) {
  const VehicleState& v = inputs.vehicle;
  const std::string control_mode = v.flavor == AutopilotFlavor::kArduPilot ? "GUIDED" : "OFFBOARD";
  if (took_over_) return {GateAction::kSilent, "the pilot took over; retrace no longer commands this flight"};
  if (!v.connected) {
    // Hover is still worth sending once retrace had control: the link may
    // be lossy rather than gone.
    return {had_control_ ? GateAction::kHover : GateAction::kSilent,
            v.last_heartbeat_s < 0 ? "no autopilot heard yet" : "the autopilot's heartbeat stopped (link lost)"};
  }
  if (had_control_ && (!v.armed || !v.in_control_mode)) {
    took_over_ = true;
    return {GateAction::kSilent, std::string("the pilot took over (") + (v.armed ? "armed" : "disarmed") + ", " +
                                     v.mode + "): retrace stopped commanding"};
  }
  if (!v.armed) return {GateAction::kSilent, "waiting for the pilot to arm"};
  if (!v.in_control_mode) {
    // PX4 accepts OFFBOARD only while set-points stream (its offboard
    // guide); zero velocity, which it ignores in any other mode.
    if (v.flavor == AutopilotFlavor::kPx4) {
      return {GateAction::kHover, "waiting for OFFBOARD (now " + v.mode +
                                      "); streaming hover set-points, which PX4 "
                                      "needs before it accepts the switch"};
    }
    return {GateAction::kSilent, "waiting for " + control_mode + " (now " + v.mode + ")"};
  }
  had_control_ = true;
  if (inputs.camera_age_s > options_.camera_timeout_s) {
    return {GateAction::kHover, "no camera frame for " + Seconds(inputs.camera_age_s, 2) + ": hovering"};
  }
  if (!v.heading_deg || !v.height_m) {
    return {GateAction::kHover, std::string("no fresh ") + (!v.heading_deg ? "heading (ATTITUDE)" : "height") +
                                    " from the autopilot: hovering"};
  }
  return {GateAction::kCommand, ""};
}

}  // namespace retrace::mavlink

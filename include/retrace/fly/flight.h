#pragma once

// One on-board flight: a live camera, the Navigator, and a MAVLink vehicle
// link, in one loop (`retrace fly`, `retrace teach --camera --mavlink`).
// Frames and the autopilot's heading and height go into the same Navigator
// the simulator, the CLI replay and the ROS node fly; its velocity comes out
// through the ControlGate's safety rules to the autopilot.

#include <optional>
#include <set>
#include <string>

#include "retrace/fly/camera_source.h"
#include "retrace/mavlink/vehicle_link.h"
#include "retrace/navigator/navigator.h"

namespace retrace {

struct FlightOptions {
  mavlink::ControlGateOptions gate;
  // Ask the autopilot for OFFBOARD / GUIDED when armed (`--set-mode`), and
  // to arm (`--arm`); off, retrace never changes either. Each is asked
  // once, and again only after a temporary refusal (PX4's OFFBOARD before
  // it has seen set-points stream): never after the vehicle was armed or
  // in that mode, so the pilot's disarm or switch stands.
  bool set_mode = false;
  bool arm = false;
  // `--takeoff H`: arm if need be and take off to H metres above home
  // before asking for control (0 = the pilot takes off). The height is
  // reached when the autopilot's height is within takeoff_tolerance_m.
  // PX4: arm, NAV_TAKEOFF (AUTO.TAKEOFF), then OFFBOARD as usual.
  // ArduCopter takes off only in GUIDED: GUIDED (asked without
  // --set-mode), arm, NAV_TAKEOFF, with no set-point until it is up (one
  // would replace its take-off). A take-off not up within
  // takeoff_timeout_s ends the flight.
  double takeoff_height_m = 0;
  double takeoff_tolerance_m = 0.3;
  double takeoff_timeout_s = 60;
  // After a stop request (Ctrl-C) or the route's end: hover this long, then
  // stop sending, so the autopilot's own failsafe takes over cleanly.
  double hover_after_stop_s = 1.0;
  // The set-point rate floor while commanding (mavlink::VehicleLinkOptions).
  double min_setpoint_rate_hz = 10;
  Status Check() const;
};

// What one turn of the loop did, for the status line and repeat.csv.
struct FlightTick {
  double now_s = 0;
  bool frame = false;  // a camera frame was processed
  std::uint64_t frame_number = 0;
  FrameResult result;  // the navigator's, when `frame`
  mavlink::VehicleState vehicle;
  mavlink::GateDecision gate;
  bool sent = false;  // a set-point went out
  VelocityCommand sent_command;
  Status problem;  // a link or camera error this turn (the loop goes on)
};

enum class FlightEnd { kRunning, kRouteFinished, kStopped, kPilotTookOver, kCameraEnded };
const char* FlightEndName(FlightEnd end);

class Flight {
 public:
  // All three outlive the Flight; the navigator is already teaching or
  // repeating (StartTeach / StartRepeat).
  Flight(Navigator* navigator, mavlink::VehicleLink* link, CameraSource* camera, const FlightOptions& options = {});

  // One turn: reads the link, takes the newest frame (waiting up to
  // `frame_wait`), steps the navigator and sends what the gate allows. On
  // the SteadySeconds() clock, as the camera's stamps.
  FlightTick Step(std::chrono::milliseconds frame_wait);
  // Ctrl-C: hover for hover_after_stop_s, then end.
  void RequestStop();
  FlightEnd end() const { return end_; }
  const std::string& end_reason() const { return end_reason_; }

 private:
  void FeedTelemetry(const mavlink::VehicleState& vehicle, double now_s);
  void TakeFrame(std::chrono::milliseconds frame_wait, FlightTick* tick);
  mavlink::GateDecision Decide(const mavlink::VehicleState& vehicle, double now_s);
  void Send(FlightTick* tick);
  void AskForControl(const mavlink::VehicleState& vehicle, double now_s, FlightTick* tick);
  void AskForControlMode(double now_s, FlightTick* tick);
  // The take-off's next step; true while it is not done (the vehicle is not
  // yet at its height), so control is not asked for.
  bool TakeOff(const mavlink::VehicleState& vehicle, double now_s, FlightTick* tick);
  // Whether `command` may be asked for (again) now, by where its last
  // request stands; a refusal or silence goes into the tick once.
  bool MayAsk(std::uint16_t command, double now_s, FlightTick* tick);
  void Finish(FlightEnd end, const std::string& reason, double now_s);

  Navigator* navigator_;
  mavlink::VehicleLink* link_;
  CameraSource* camera_;
  FlightOptions options_;
  mavlink::ControlGate gate_;
  double last_frame_s_ = -1;
  VelocityCommand last_command_;
  double navigator_hovering_lost_s_ = 0;  // the last frame's lost_for_s when its command was the lost hover
  bool was_armed_ = false, had_control_mode_ = false, airborne_ = false;
  std::set<std::uint16_t> reported_refusals_;  // command ids
  double takeoff_since_s_ = -1;                // when the take-off began (the link first heard)
  double armed_waiting_since_s_ = -1;          // armed, not yet in the control mode
  // Stopping: hover until then, then end_ is set.
  std::optional<double> hover_until_s_;
  FlightEnd pending_end_ = FlightEnd::kRunning;
  std::string pending_reason_;
  FlightEnd end_ = FlightEnd::kRunning;
  std::string end_reason_;
};

}  // namespace retrace

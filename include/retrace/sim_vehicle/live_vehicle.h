#pragma once

// The simulator as a MAVLink vehicle (issue 19, part 6): the simulated
// world, quadrotor and noisy sensors run in real time behind a simulated
// PX4 (AutopilotModel) on a real MAVLink transport, and the camera goes out as
// H.264 over RTP (RtpVideoSender). A separate `retrace fly` process flies
// it as it would a drone; the vehicle knows where it really went and
// judges the flight by the in-process simulator's rules (JudgeFlight).

#include <atomic>
#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/navigator/ground_velocity_loop.h"
#include "retrace/sim/simulation.h"
#include "retrace/sim_vehicle/autopilot_model.h"
#include "retrace/sim_vehicle/rtp_video.h"

namespace retrace::sim_vehicle {

// Failures to inject, in seconds after the vehicle first entered OFFBOARD
// (a start-up's length varies; the flight's clock does not). Negative: none.
struct FaultScript {
  double video_cut_at_s = -1, video_cut_for_s = 0;  // no video packets
  double link_cut_at_s = -1, link_cut_for_s = 0;    // the vehicle sends no MAVLink
  double pilot_mode_switch_at_s = -1;               // the pilot flips to POSCTL
  Status Check() const;
  bool any() const { return video_cut_at_s >= 0 || link_cut_at_s >= 0 || pilot_mode_switch_at_s >= 0; }
};

struct LiveVehicleOptions {
  sim::SimOptions sim;              // world, camera (and so the video size), vehicle, sensors, frame rate, completion
  std::string mavlink_url;          // e.g. udpout://127.0.0.1:14540, as PX4 SITL talks to its companion
  RtpVideoOptions video;            // host and port; size and rate come from `sim`
  std::string sdp_path;             // where the stream's SDP is written ("" = not written)
  AutopilotModelOptions autopilot;  // home_amsl_m and start_armed are set from the start
  // On the ground below the route's start, disarmed, for `fly --takeoff`;
  // otherwise hovering at the start, armed, in POSCTL.
  bool start_on_ground = false;
  // PX4's and ArduCopter's velocity controllers fly a set-point over the
  // ground, on their estimator's velocity (here the simulator's optical
  // flow, as sim repeat's navigator gets it), so wind does not carry the
  // vehicle off; `autopilot_velocity` is that loop. Off: set-points are
  // flown through the air, as the simulator's quadrotor takes them.
  bool autopilot_holds_ground = true;
  GroundVelocityLoopOptions autopilot_velocity;
  // Ends: this long after leaving OFFBOARD (the companion let go, or a
  // failsafe), or with no OFFBOARD at all after wait_for_offboard_s.
  double end_after_offboard_s = 3;
  double wait_for_offboard_s = 60;
  double max_seconds = 600;
  FaultScript faults;
  Status Check() const;
};

// What the companion sent while a fault lasted (after `grace_s`, the time
// retrace's link is allowed to notice it).
struct FaultReport {
  std::string kind;  // "video cut", "link cut", "pilot mode switch"
  double at_s = 0, for_s = 0, grace_s = 0;
  int setpoints = 0;            // heard after the grace
  double max_setpoint_mps = 0;  // their largest speed (0 = hover)
  double max_setpoint_dps = 0;  // and yaw rate
};

struct LiveVehicleRun {
  Status status;
  sim::FlightVerdict verdict;  // `finished`: the companion flew it in OFFBOARD and let go
  double time_s = 0, offboard_s = 0;
  int frames = 0, setpoints = 0, setpoints_refused = 0, overruns = 0;
  int takeoffs_abandoned = 0;  // ArduCopter: a set-point came during the climb
  double cross_track_mean_m = 0, cross_track_max_m = 0;
  std::vector<AutopilotEvent> events;
  std::vector<FaultReport> faults;
  std::vector<sim::Sample> path;
};

// Runs until the flight ends (LiveVehicleOptions) or `*stop` turns true.
// `taught` is the teach flight's ground truth (SimulateTeach), whose start
// the vehicle hovers at, armed, in POSCTL, as a pilot would leave it (or
// stands below, disarmed: start_on_ground).
LiveVehicleRun RunLiveVehicle(const LiveVehicleOptions& options, const std::vector<sim::Sample>& taught,
                              const std::atomic<bool>* stop);

}  // namespace retrace::sim_vehicle

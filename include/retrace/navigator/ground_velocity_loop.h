#pragma once

#include "retrace/core/status.h"
#include "retrace/core/telemetry.h"
#include "retrace/core/velocity_command.h"

namespace retrace {

// Holds the set-point's horizontal speeds over the ground. The engine's
// forward and sideways speeds are speeds over the ground (the teacher's
// seconds, the lateral correction's metres), but a vehicle commanded
// through the air drifts with the wind: at 1 m/s of cross wind the drift
// is as fast as the cruise, and the funnel lane, which steers the heading
// only, never takes it back. An autopilot whose velocity set-points are
// over the ground (PX4 and ArduPilot in offboard / guided mode) closes
// this loop on its own estimator; a vehicle commanded through the air or
// by tilt, as the simulator's quadrotor is, gets it here, on the ground
// velocity it reports (Telemetry::forward_speed_mps, lateral_speed_mps:
// an optical-flow sensor). On an autopilot that already holds it the
// error stays near zero, and so does the correction.
//
// A PI loop: correction = proportional x error + the integral of
// integral_per_s x error. The integral is what the wind costs, so it is
// kept in the world's frame (east, north) and turned into the body's by
// the heading: after a turn on the spot it still holds the same wind. With
// the AR.Drone's 0.5 s velocity lag (sim::QuadrotorOptions) the defaults
// put the closed loop's poles at -1/s and -2/s: no overshoot, a gust
// halved in about a second. Valid C++17.
struct GroundVelocityLoopOptions {
  bool enabled = true;
  double proportional = 0.5;        // m/s of correction per m/s of error
  double integral_per_s = 1.0;      // 1/s
  double max_correction_mps = 1.5;  // the integral's bound: the strongest wind it holds against
  // Sideways only: the drift the loop measured (the sideways error,
  // integrated) taken back at this rate, m/s per metre. A PI loop on a
  // velocity leaves a gust's displacement in place (a gust of g m/s moves
  // the vehicle g / integral_per_s metres for good), and only the views
  // would take it back. Not ahead: there the engine's speed policy and
  // the route odometer decide where the vehicle is. The drift is kept in
  // the world's frame, so a turn leaves behind what is no longer
  // sideways, and it leaks away over drift_leak_s, since the flow's own
  // noise and scale error add up too. Off: at 0.25 on two windy routes it
  // did not lower the largest cross-track error (docs/simulator.md).
  double drift_gain_per_s = 0;
  double drift_leak_s = 10;
  double max_drift_m = 3;
  // A gap between two frames longer than this (a lost camera, frames
  // refused for want of telemetry) restarts the loop: an integral learnt
  // before it may describe another wind, and an error over the gap was
  // never measured.
  double max_gap_s = 0.5;
  Status Check() const;
};

// The loop's report on one set-point.
struct GroundVelocityCorrection {
  bool active = false;                           // both ground speeds were there and the loop acted
  double forward_mps = 0, lateral_mps = 0;       // added to the set-point, body frame
  double wind_east_mps = 0, wind_north_mps = 0;  // minus the integral: the air's motion it holds against
  double drift_m = 0;                            // the sideways drift being taken back, + = right
};

class GroundVelocityLoop {
 public:
  explicit GroundVelocityLoop(const GroundVelocityLoopOptions& options = {}) : options_(options) {}
  // The next set-point flies on from zero: a new repeat, or after a hover.
  void Reset();
  // `command`'s forward and lateral speeds are what the vehicle should do
  // over the ground; they come back corrected. Without a ground speed in
  // either axis, or with a heading that is not a number, the command is
  // left as it is and the loop restarts: never act on numbers that are
  // not there.
  GroundVelocityCorrection Correct(const Telemetry& telemetry, VelocityCommand* command);

 private:
  struct Axes {
    double s, c;  // sin and cos of the heading
  };
  void AddToIntegral(double error_forward, double error_lateral, double dt, const Axes& axes);
  void AddDrift(double unasked_error_lateral, double dt, const Axes& axes);

  GroundVelocityLoopOptions options_;
  bool started_ = false;
  double last_stamp_s_ = 0;
  double push_east_mps_ = 0, push_north_mps_ = 0;  // the integral, world frame: minus the wind
  double drift_east_m_ = 0, drift_north_m_ = 0;    // unintended sideways motion, world frame
};

}  // namespace retrace

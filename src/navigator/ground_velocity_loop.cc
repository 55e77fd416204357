#include "retrace/navigator/ground_velocity_loop.h"

#include <cmath>
#include <string>

namespace retrace {

Status GroundVelocityLoopOptions::Check() const {
  if (!(proportional >= 0 && proportional <= 10) || !(integral_per_s >= 0 && integral_per_s <= 20)) {
    return Status::InvalidArgument(
        "ground velocity loop: proportional must be in [0, 10] and integral_per_s in [0, 20] "
        "1/s, got " +
        std::to_string(proportional) + " and " + std::to_string(integral_per_s));
  }
  if (!(max_correction_mps >= 0 && max_correction_mps <= kMaxGroundSpeedMps)) {
    return Status::InvalidArgument("ground velocity loop: max_correction_mps must be in [0, 50], got " +
                                   std::to_string(max_correction_mps));
  }
  if (!(drift_gain_per_s >= 0 && drift_gain_per_s <= 10) || !(drift_leak_s > 0 && drift_leak_s <= 1000) ||
      !(max_drift_m >= 0 && max_drift_m <= 100)) {
    return Status::InvalidArgument(
        "ground velocity loop: drift_gain_per_s must be in [0, 10], drift_leak_s in (0, "
        "1000] s and max_drift_m in [0, 100] m");
  }
  if (!(max_gap_s > 0 && std::isfinite(max_gap_s))) {
    return Status::InvalidArgument("ground velocity loop: max_gap_s must be > 0, got " + std::to_string(max_gap_s));
  }
  return Status::Ok();
}

void GroundVelocityLoop::Reset() {
  started_ = false;
  push_east_mps_ = push_north_mps_ = 0;
  drift_east_m_ = drift_north_m_ = 0;
}

namespace {

void ClampLength(double limit, double* x, double* y) {
  const double length = std::hypot(*x, *y);
  if (length > limit) {
    *x *= limit / length;
    *y *= limit / length;
  }
}

}  // namespace

GroundVelocityCorrection GroundVelocityLoop::Correct(const Telemetry& telemetry, VelocityCommand* command) {
  GroundVelocityCorrection correction;
  if (!options_.enabled || !IsPlausibleGroundSpeed(telemetry.forward_speed_mps) ||
      !IsPlausibleGroundSpeed(telemetry.lateral_speed_mps) || !std::isfinite(telemetry.heading_deg) ||
      !std::isfinite(telemetry.timestamp) || !std::isfinite(command->forward_mps) ||
      !std::isfinite(command->lateral_mps)) {
    Reset();
    return correction;
  }
  const double dt = started_ ? telemetry.timestamp - last_stamp_s_ : 0;
  if (!(dt >= 0 && dt <= options_.max_gap_s)) Reset();
  const double psi = telemetry.heading_deg * M_PI / 180;
  const Axes axes{std::sin(psi), std::cos(psi)};
  // The drift is what the vehicle did sideways that was not asked for;
  // taking it back is part of what is asked, so the PI loop holds the
  // sum (a cascade: the drift sets the velocity loop's set-point).
  if (started_) AddDrift(command->lateral_mps - telemetry.lateral_speed_mps, dt, axes);
  correction.drift_m = drift_east_m_ * axes.c - drift_north_m_ * axes.s;
  const double take_back = -options_.drift_gain_per_s * correction.drift_m;
  const double error_forward = command->forward_mps - telemetry.forward_speed_mps;
  const double error_lateral = command->lateral_mps + take_back - telemetry.lateral_speed_mps;
  if (started_) AddToIntegral(error_forward, error_lateral, dt, axes);
  started_ = true;
  last_stamp_s_ = telemetry.timestamp;
  correction.active = true;
  correction.wind_east_mps = -push_east_mps_;  // the loop pushes against the wind
  correction.wind_north_mps = -push_north_mps_;
  correction.forward_mps = options_.proportional * error_forward + push_east_mps_ * axes.s + push_north_mps_ * axes.c;
  correction.lateral_mps =
      take_back + options_.proportional * error_lateral + push_east_mps_ * axes.c - push_north_mps_ * axes.s;
  command->forward_mps += correction.forward_mps;
  command->lateral_mps += correction.lateral_mps;
  return correction;
}

// Body forward = (s, c) in (east, north); body right = (c, -s).
void GroundVelocityLoop::AddToIntegral(double error_forward, double error_lateral, double dt, const Axes& axes) {
  const double gain = options_.integral_per_s * dt;
  push_east_mps_ += gain * (error_forward * axes.s + error_lateral * axes.c);
  push_north_mps_ += gain * (error_forward * axes.c - error_lateral * axes.s);
  ClampLength(options_.max_correction_mps, &push_east_mps_, &push_north_mps_);
}

void GroundVelocityLoop::AddDrift(double unasked_error_lateral, double dt, const Axes& axes) {
  const double leak = std::exp(-dt / options_.drift_leak_s);
  drift_east_m_ = leak * drift_east_m_ - unasked_error_lateral * dt * axes.c;
  drift_north_m_ = leak * drift_north_m_ + unasked_error_lateral * dt * axes.s;
  ClampLength(options_.max_drift_m, &drift_east_m_, &drift_north_m_);
}

}  // namespace retrace

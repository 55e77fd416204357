#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/core/velocity_command.h"
#include "retrace/sim/world.h"

namespace retrace::sim {

struct QuadrotorOptions {
  // First-order lags of the inner loop, seconds.
  double velocity_lag_s = 0.5;
  double vertical_lag_s = 0.3;
  double yaw_lag_s = 0.2;
  // Limits.
  double max_speed_mps = 2;
  double max_vertical_mps = 1;
  double max_yaw_rate_dps = 90;
  // Optional wind: a steady part plus gusts (random walk), m/s.
  Vec3 wind;
  double gust_mps = 0;
  double max_gust_mps = 0;  // > 0: gusts never stronger than this
  std::uint64_t seed = 3;
  Status Check() const;
};

struct QuadrotorState {
  Vec3 position;
  double heading_deg = 0;
  double forward_mps = 0, lateral_mps = 0, vertical_mps = 0, yaw_rate_dps = 0;  // of the body, through the air
  Vec3 ground_velocity;  // m/s: the body's velocity with the wind's, as the last step moved the vehicle
};

// A velocity-commanded quadrotor: the body velocities and yaw rate follow
// the (clamped) commands through first-order lags; the ground is solid.
class Quadrotor {
 public:
  Quadrotor(const World* world, QuadrotorOptions options = {});
  void Reset(const QuadrotorState& state);
  void Step(const VelocityCommand& command, double dt_s);
  const QuadrotorState& state() const { return state_; }
  // Adds a heading change at once (the paper's collision test).
  void Kick(double yaw_deg);

 private:
  const World* world_;
  QuadrotorOptions options_;
  QuadrotorState state_;
  Vec3 gust_;
  std::mt19937_64 random_;
};

// Magnetometer with noise, a fixed bias (a badly calibrated compass, or
// iron nearby) and a slowly drifting one; altimeter with noise and a drift
// (a barometer as the weather changes).
struct SensorOptions {
  double heading_noise_deg = 1.0;
  double heading_bias_deg = 0;
  double heading_bias_drift_deg_per_sqrt_s = 0.2;
  double altitude_noise_m = 0.05;
  double altitude_drift_mps = 0;
  // A ground-velocity estimate in the body's frame (an optical-flow
  // sensor, an autopilot's estimator): white noise, and a scale error, the
  // flow's height read a few percent off. 3 % low: the odometer that reads
  // it then errs late, the side that carries a vehicle past the route's
  // end. Each axis has its own random stream, so that the other readings
  // stay as they were without it.
  bool ground_speed = true;
  double ground_speed_noise_mps = 0.1;
  double ground_speed_scale = 0.97;
  std::uint64_t seed = 5;
};

class Sensors {
 public:
  explicit Sensors(SensorOptions options = {});
  // Readings for the state after dt_s more seconds.
  void Read(const QuadrotorState& state, double dt_s, double* heading_deg, double* altitude_m);
  // The ground velocity ahead and to the right
  // (Telemetry::forward_speed_mps, lateral_speed_mps); NaN without the
  // sensor.
  void ReadGroundVelocity(const QuadrotorState& state, double* forward_mps, double* lateral_mps);

 private:
  SensorOptions options_;
  double bias_deg_ = 0;
  double elapsed_s_ = 0;
  std::mt19937_64 random_;
  std::mt19937_64 ground_speed_random_, ground_lateral_random_;
};

// The teach flight's pilot: heads for the next waypoint, slows down in
// turns, holds the waypoint's altitude.
class ScriptedPilot {
 public:
  ScriptedPilot(std::vector<Vec3> waypoints, double speed_mps);
  // Moves on past a waypoint within 1.5 m; then the command for this step.
  VelocityCommand Command(const QuadrotorState& state);
  bool done() const { return target_ >= waypoints_.size(); }
  // Where the flight starts: the first waypoint, facing the second.
  QuadrotorState Start() const;

 private:
  std::vector<Vec3> waypoints_;
  double speed_mps_;
  std::size_t target_ = 1;
};

}  // namespace retrace::sim

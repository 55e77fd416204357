#include "retrace/sim/vehicle.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "retrace/control/funnel_lane.h"
#include "retrace/core/angles.h"

namespace retrace::sim {

Status QuadrotorOptions::Check() const {
  if (!(velocity_lag_s > 0 && vertical_lag_s > 0 && yaw_lag_s > 0)) {
    return Status::InvalidArgument("quadrotor: lags must be > 0 s");
  }
  if (!(max_speed_mps > 0 && max_vertical_mps > 0 && max_yaw_rate_dps > 0)) {
    return Status::InvalidArgument("quadrotor: limits must be > 0");
  }
  if (!(gust_mps >= 0 && max_gust_mps >= 0)) return Status::InvalidArgument("quadrotor: gusts must be >= 0 m/s");
  return Status::Ok();
}

Quadrotor::Quadrotor(const World* world, QuadrotorOptions options)
    : world_(world), options_(options), random_(options.seed) {}

void Quadrotor::Reset(const QuadrotorState& state) {
  state_ = state;
  gust_ = {};
}

void Quadrotor::Kick(double yaw_deg) { state_.heading_deg = WrapDegrees360(state_.heading_deg + yaw_deg); }

void Quadrotor::Step(const VelocityCommand& command, double dt_s) {
  auto follow = [dt_s](double current, double target, double lag) {
    return current + (target - current) * (1 - std::exp(-dt_s / lag));
  };
  const double vmax = options_.max_speed_mps;
  state_.forward_mps =
      follow(state_.forward_mps, std::clamp(command.forward_mps, -vmax, vmax), options_.velocity_lag_s);
  state_.lateral_mps =
      follow(state_.lateral_mps, std::clamp(command.lateral_mps, -vmax, vmax), options_.velocity_lag_s);
  state_.vertical_mps = follow(state_.vertical_mps,
                               std::clamp(command.vertical_mps, -options_.max_vertical_mps, options_.max_vertical_mps),
                               options_.vertical_lag_s);
  state_.yaw_rate_dps = follow(state_.yaw_rate_dps,
                               std::clamp(command.yaw_rate_dps, -options_.max_yaw_rate_dps, options_.max_yaw_rate_dps),
                               options_.yaw_lag_s);
  if (options_.gust_mps > 0) {
    std::normal_distribution<double> n(0, options_.gust_mps * std::sqrt(dt_s));
    gust_ = {0.98 * gust_.x + n(random_), 0.98 * gust_.y + n(random_), 0};
    const double strength = std::hypot(gust_.x, gust_.y);
    if (options_.max_gust_mps > 0 && strength > options_.max_gust_mps) {
      gust_.x *= options_.max_gust_mps / strength;
      gust_.y *= options_.max_gust_mps / strength;
    }
  }
  state_.heading_deg = WrapDegrees360(state_.heading_deg + state_.yaw_rate_dps * dt_s);
  double vx = 0, vy = 0;
  BodyToEastNorth(state_.heading_deg, state_.forward_mps, state_.lateral_mps, &vx, &vy);
  state_.ground_velocity = {vx + options_.wind.x + gust_.x, vy + options_.wind.y + gust_.y,
                            state_.vertical_mps + options_.wind.z};
  state_.position.x += state_.ground_velocity.x * dt_s;
  state_.position.y += state_.ground_velocity.y * dt_s;
  state_.position.z += state_.ground_velocity.z * dt_s;
  const double ground = world_->TerrainHeight(state_.position.x, state_.position.y) + 0.2;
  state_.position.z = std::max(state_.position.z, ground);
}

Sensors::Sensors(SensorOptions options)
    : options_(options),
      random_(options.seed),
      ground_speed_random_(options.seed ^ 0x9e3779b97f4a7c15ULL),
      ground_lateral_random_(options.seed ^ 0xbf58476d1ce4e5b9ULL) {}

void Sensors::ReadGroundVelocity(const QuadrotorState& state, double* forward_mps, double* lateral_mps) {
  if (!options_.ground_speed) {
    *forward_mps = *lateral_mps = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  double along = 0, right = 0;
  EastNorthToBody(state.heading_deg, state.ground_velocity.x, state.ground_velocity.y, &along, &right);
  std::normal_distribution<double> noise(0, options_.ground_speed_noise_mps);
  *forward_mps = options_.ground_speed_scale * along + noise(ground_speed_random_);
  *lateral_mps = options_.ground_speed_scale * right + noise(ground_lateral_random_);
}

void Sensors::Read(const QuadrotorState& state, double dt_s, double* heading_deg, double* altitude_m) {
  std::normal_distribution<double> unit(0, 1);
  bias_deg_ += options_.heading_bias_drift_deg_per_sqrt_s * std::sqrt(std::max(dt_s, 0.0)) * unit(random_);
  elapsed_s_ += std::max(dt_s, 0.0);
  *heading_deg = WrapDegrees360(state.heading_deg + options_.heading_bias_deg + bias_deg_ +
                                options_.heading_noise_deg * unit(random_));
  *altitude_m = state.position.z + options_.altitude_drift_mps * elapsed_s_ + options_.altitude_noise_m * unit(random_);
}

namespace {

double Bearing(const Vec3& from, const Vec3& to) {
  return WrapDegrees360(std::atan2(to.x - from.x, to.y - from.y) * 180 / M_PI);
}

}  // namespace

ScriptedPilot::ScriptedPilot(std::vector<Vec3> waypoints, double speed_mps)
    : waypoints_(std::move(waypoints)), speed_mps_(speed_mps) {}

QuadrotorState ScriptedPilot::Start() const {
  QuadrotorState start;
  if (waypoints_.size() < 2) return start;
  start.position = waypoints_[0];
  start.heading_deg = Bearing(waypoints_[0], waypoints_[1]);
  return start;
}

VelocityCommand ScriptedPilot::Command(const QuadrotorState& s) {
  VelocityCommand command;
  // A waypoint straight above or below the last one is a climb in place:
  // reached at its height, not on arrival.
  auto in_place = [&] {
    return std::hypot(waypoints_[target_].x - waypoints_[target_ - 1].x,
                      waypoints_[target_].y - waypoints_[target_ - 1].y) < 0.5;
  };
  auto reached = [&] {
    const Vec3& w = waypoints_[target_];
    return std::hypot(w.x - s.position.x, w.y - s.position.y) < 1.5 &&
           (!in_place() || std::abs(w.z - s.position.z) < 0.15);
  };
  while (!done() && reached()) ++target_;
  if (done()) return command;
  const Vec3& w = waypoints_[target_];
  command.vertical_mps = std::clamp(w.z - s.position.z, -0.5, 0.5);
  if (in_place()) return command;
  const double error = AngleDifferenceDegrees(Bearing(s.position, w), s.heading_deg);
  command.yaw_rate_dps = std::clamp(1.5 * error, -30.0, 30.0);
  command.forward_mps = speed_mps_ * std::max(0.2, std::cos(error * M_PI / 180));
  return command;
}

}  // namespace retrace::sim

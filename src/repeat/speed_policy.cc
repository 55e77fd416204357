#include "retrace/repeat/speed_policy.h"

#include <algorithm>
#include <cmath>

namespace retrace {

Status SpeedPolicyOptions::Check() const {
  if (!(cruise_speed_mps >= min_speed_mps && min_speed_mps >= 0)) {
    return Status::InvalidArgument("speed: need cruise_speed_mps >= min_speed_mps >= 0");
  }
  if (!(taught_speed_mps >= 0) || !std::isfinite(taught_speed_mps)) {
    return Status::InvalidArgument("speed: taught_speed_mps must be a finite number >= 0 (0: the cruise speed)");
  }
  if (!(turn_slowdown >= 0)) return Status::InvalidArgument("speed: turn_slowdown must be >= 0");
  if (!(place_known_speed_factor >= 0 && place_known_speed_factor <= 1)) {
    return Status::InvalidArgument("speed: place_known_speed_factor must be in [0, 1]");
  }
  if (!(climb_in_place_rate_mps >= 0)) return Status::InvalidArgument("speed: climb_in_place_rate_mps must be >= 0");
  if (!(full_turn_rate_dps >= 0)) return Status::InvalidArgument("speed: full_turn_rate_dps must be >= 0");
  if (!(turn_overdue_after >= 0) || !std::isfinite(turn_overdue_after)) {
    return Status::InvalidArgument("speed: turn_overdue_after must be a finite number >= 0 (0 = off)");
  }
  if (!(turn_done_deg >= 0 && turn_done_deg <= 180)) {
    return Status::InvalidArgument("speed: turn_done_deg must be in [0, 180] degrees");
  }
  if (!(max_turn_hold_s >= 0) || !std::isfinite(max_turn_hold_s)) {
    return Status::InvalidArgument("speed: max_turn_hold_s must be a finite number of seconds >= 0");
  }
  if (!(min_turn_speed_factor > 0 && min_turn_speed_factor <= 1)) {
    return Status::InvalidArgument("speed: min_turn_speed_factor must be in (0, 1]");
  }
  return Status::Ok();
}

double SpeedPolicy::ForwardSpeed(int matches, int min_matches, double heading_correction_deg,
                                 double taught_turn_rate_dps, double taught_climb_rate_mps) const {
  const SpeedPolicyOptions& o = options_;
  const double confidence =
      std::clamp(static_cast<double>(matches - min_matches) / std::max(1, o.confident_matches - min_matches), 0.0, 1.0);
  double speed = o.min_speed_mps + confidence * (o.cruise_speed_mps - o.min_speed_mps);
  speed *= std::cos(std::min(std::abs(heading_correction_deg) * o.turn_slowdown, 90.0) * M_PI / 180);
  if (o.full_turn_rate_dps > 0) {
    speed *= std::clamp(1 - taught_turn_rate_dps / o.full_turn_rate_dps, o.min_turn_speed_factor, 1.0);
  }
  if (ClimbsInPlace(taught_climb_rate_mps)) {
    speed = std::min(speed, o.cruise_speed_mps * o.min_turn_speed_factor);
  }
  return speed;
}

double SpeedPolicy::PlaceKnownSpeed(int start_matches, int min_matches, double heading_correction_deg,
                                    double taught_turn_rate_dps, double taught_climb_rate_mps) const {
  const double vouched =
      ForwardSpeed(start_matches, min_matches, heading_correction_deg, taught_turn_rate_dps, taught_climb_rate_mps);
  return std::max(lost_speed(), options_.place_known_speed_factor * vouched);
}

bool SpeedPolicy::TurnsInPlace(double taught_turn_rate_dps) const {
  const SpeedPolicyOptions& o = options_;
  return o.full_turn_rate_dps > 0 && 1 - taught_turn_rate_dps / o.full_turn_rate_dps <= o.min_turn_speed_factor;
}

bool SpeedPolicy::ClimbsInPlace(double taught_climb_rate_mps) const {
  return options_.climb_in_place_rate_mps > 0 && taught_climb_rate_mps > options_.climb_in_place_rate_mps;
}

double SpeedPolicy::TurnBudget(double taught_turn_rate_dps, double seconds_in_turn, double taught_seconds) const {
  if (!(options_.turn_overdue_after > 0) || !(taught_seconds > 0) || !std::isfinite(taught_seconds)) return 1;
  return TurnsInPlace(taught_turn_rate_dps) && seconds_in_turn > options_.turn_overdue_after * taught_seconds ? 0 : 1;
}

bool SpeedPolicy::TurnDone(double taught_turn_rate_dps, double seconds_in_turn, double taught_seconds,
                           double heading_to_go_deg) const {
  if (TurnBudget(taught_turn_rate_dps, seconds_in_turn, taught_seconds) != 0) return false;
  const double held_s = seconds_in_turn - options_.turn_overdue_after * taught_seconds;
  return std::abs(heading_to_go_deg) <= options_.turn_done_deg || held_s > options_.max_turn_hold_s;
}

}  // namespace retrace

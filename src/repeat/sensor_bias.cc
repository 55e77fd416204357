#include "retrace/repeat/sensor_bias.h"

#include <algorithm>
#include <cmath>

#include "retrace/core/angles.h"

namespace retrace {

Status SensorBiasOptions::Check() const {
  if (min_matches < 1) return Status::InvalidArgument("sensor bias: min_matches must be >= 1");
  if (!(rate > 0 && rate <= 1)) return Status::InvalidArgument("sensor bias: rate must be in (0, 1]");
  if (!(max_turn_rate_dps >= 0) || !(max_heading_deg > 0 && max_heading_deg <= 180) || !(max_height_m > 0) ||
      !std::isfinite(max_turn_rate_dps) || !std::isfinite(max_height_m)) {
    return Status::InvalidArgument("sensor bias: limits must be finite and > 0 (heading at most 180 degrees)");
  }
  return Status::Ok();
}

void SensorBiasEstimator::Update(double image_heading_deg, double image_height_m, const SensorTargets& taught,
                                 int matches, double taught_turn_rate_dps) {
  if (!options_.enabled || matches < options_.min_matches ||
      std::abs(taught_turn_rate_dps) > options_.max_turn_rate_dps || !std::isfinite(image_heading_deg) ||
      !std::isfinite(image_height_m)) {
    return;
  }
  const double heading = AngleDifferenceDegrees(image_heading_deg, taught.heading_deg);
  const double height = image_height_m - taught.altitude_m;
  if (std::abs(heading) <= options_.max_heading_deg) heading_deg_ += options_.rate * (heading - heading_deg_);
  if (options_.learn_height && std::abs(height) <= options_.max_height_m) {
    height_m_ += options_.rate * (height - height_m_);
  }
}

SensorTargets SensorBiasEstimator::Correct(const SensorTargets& taught) const {
  if (!options_.enabled) return taught;
  return {WrapDegrees360(taught.heading_deg + heading_deg_), taught.altitude_m + height_m_};
}

}  // namespace retrace

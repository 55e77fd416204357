#include "retrace/repeat/sensor_targets.h"

#include <cmath>

#include "retrace/core/angles.h"

namespace retrace {

Status SensorTargetOptions::Check() const {
  if (!(turn_rate_dps >= 0)) return Status::InvalidArgument("sensor targets: turn_rate_dps must be >= 0");
  return Status::Ok();
}

namespace {

// The teacher's time over segment s as stored: may be zero, negative or
// not finite in a clockless or crafted route, which each reader handles.
double StoredSeconds(const std::vector<KeyframeMeta>& meta, std::size_t s) {
  return meta[s + 1].timestamp - meta[s].timestamp;
}

// One field of every keyframe, as stored.
std::vector<double> EachKeyframe(const std::vector<KeyframeMeta>& meta, double KeyframeMeta::*field) {
  std::vector<double> values;
  values.reserve(meta.size());
  for (const KeyframeMeta& m : meta) values.push_back(m.*field);
  return values;
}

}  // namespace

double TaughtTurnRate(const std::vector<KeyframeMeta>& meta, int s) {
  const double dt = StoredSeconds(meta, static_cast<std::size_t>(s));
  if (!(dt > 0) || !std::isfinite(dt)) return 0;
  return std::abs(AngleDifferenceDegrees(meta[s + 1].heading_deg, meta[s].heading_deg)) / dt;
}

bool TaughtTurningOnTheSpot(const std::vector<KeyframeMeta>& meta, int s, const SensorTargetOptions& options) {
  return TaughtTurnRate(meta, s) > options.turn_rate_dps;
}

double TaughtClimbRate(const std::vector<KeyframeMeta>& meta, int s) {
  const double dt = StoredSeconds(meta, static_cast<std::size_t>(s));
  if (!(dt > 0) || !std::isfinite(dt)) return 0;
  const double rate = std::abs(meta[s + 1].altitude_m - meta[s].altitude_m) / dt;
  return std::isfinite(rate) ? rate : 0;
}

std::vector<double> TaughtSegmentSeconds(const std::vector<KeyframeMeta>& meta) {
  std::vector<double> seconds;
  for (std::size_t s = 0; s + 1 < meta.size(); ++s) seconds.push_back(StoredSeconds(meta, s));
  return seconds;
}

std::vector<double> TaughtHeights(const std::vector<KeyframeMeta>& meta) {
  return EachKeyframe(meta, &KeyframeMeta::altitude_m);
}

std::vector<double> TaughtHeadings(const std::vector<KeyframeMeta>& meta) {
  return EachKeyframe(meta, &KeyframeMeta::heading_deg);
}

SensorTargets SegmentSensorTargets(const std::vector<KeyframeMeta>& meta, int s, const SensorTargetOptions& options) {
  bool end_keyframe = false;
  switch (options.target) {
    case SensorTarget::kEndKeyframe: end_keyframe = true; break;
    case SensorTarget::kSegmentMean: end_keyframe = false; break;
    case SensorTarget::kTurnAware: end_keyframe = TaughtTurningOnTheSpot(meta, s, options); break;
  }
  const KeyframeMeta& a = meta[s];
  const KeyframeMeta& b = meta[s + 1];
  if (end_keyframe) return {b.heading_deg, b.altitude_m};
  return {CircularMeanDegrees(a.heading_deg, b.heading_deg), 0.5 * (a.altitude_m + b.altitude_m)};
}

}  // namespace retrace

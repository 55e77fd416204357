#pragma once

#include "retrace/core/status.h"
#include "retrace/repeat/sensor_targets.h"

namespace retrace {

// How far the magnetometer and the altimeter read off from what they read
// at teach (issue 18: a compass 15 degrees off, a barometer drifting
// 0.5 m a minute). Eq. 14 and 17 blend the taught psi_0 and Z_0 with the
// vision terms; against sensors that now read otherwise, (1 - eta) of the
// offset goes straight into the flight (7.5 degrees of a 15-degree bias at
// eta1 = 0.5). Where the funnel lane is sure of itself (many matches, the
// segment taught straight), the heading the images ask for, read on the
// compass now, is where psi_0 was taught: their difference, smoothed over
// frames, is the compass's offset; likewise for the height. The targets
// are then read on today's sensors: psi_0 + offset, Z_0 + offset.
struct SensorBiasOptions {
  // Off by default until a batch says it does no harm: on the demo route it
  // turned a compass 15 degrees off from abandoned into 1.18 / 3.38 m
  // cross-track, but the nominal flight came out at 0.31 / 0.84 m against
  // 0.25 / 0.59 m (single flights; docs/simulator.md).
  bool enabled = false;
  // The altimeter's offset too. Off: the funnel lane's height term (Eq. 16,
  // gamma2 from a nominal depth) is not unbiased enough to learn from; on
  // the demo route learning it doubled the altitude RMS (docs/simulator.md).
  bool learn_height = false;
  // Frames with fewer matches, or in a segment taught turning faster than
  // this, do not count: few matches swing the mean, and a turn taught on
  // the spot leaves the images' target and psi_0 apart by design.
  int min_matches = 30;
  double max_turn_rate_dps = 5;
  // Each frame that counts moves the estimate this fraction of the way
  // (under 2 s at 20 Hz to settle: a compass off from the start must be
  // learnt before its share of the offset has carried the vehicle aside).
  double rate = 0.03;
  // Offsets beyond these are a wrong segment, not a sensor.
  double max_heading_deg = 30;
  double max_height_m = 3;
  Status Check() const;
};

class SensorBiasEstimator {
 public:
  explicit SensorBiasEstimator(SensorBiasOptions options = {}) : options_(options) {}
  // One tracking frame: the images' heading and height targets (the
  // sensors' readings plus the funnel lane's corrections), the segment's
  // taught psi_0 and Z_0, its match count and taught turn rate.
  void Update(double image_heading_deg, double image_height_m, const SensorTargets& taught, int matches,
              double taught_turn_rate_dps);
  // psi_0 and Z_0 as today's sensors read them.
  SensorTargets Correct(const SensorTargets& taught) const;
  double heading_offset_deg() const { return heading_deg_; }
  double height_offset_m() const { return height_m_; }
  void Reset() { heading_deg_ = height_m_ = 0; }

 private:
  SensorBiasOptions options_;
  double heading_deg_ = 0, height_m_ = 0;
};

}  // namespace retrace

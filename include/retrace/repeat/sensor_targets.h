#pragma once

#include <vector>

#include "retrace/core/status.h"
#include "retrace/route/route_loader.h"

namespace retrace {

// Where psi_0 and Z_0 of Eq. 14 and 17 come from. The paper takes them
// from "the start and the end of the segment"; kSegmentMean reads that as
// the mean of the two keyframes, kEndKeyframe as the end keyframe alone.
// Each fails somewhere in the simulator: the mean stops the vehicle half-way
// into a turn taught on the spot (its view never becomes the end
// keyframe's, the localizer never moves on: 10 s stuck between two
// keyframes 9 degrees apart), while the end keyframe makes the vehicle turn
// early on long straight segments that end in a turn (mean cross-track
// error 0.52 m against 0.27 m on a 25 m, 6-keyframe route). kTurnAware,
// the default, takes the end keyframe where the segment was taught turning
// faster than turn_rate_dps and the mean elsewhere.
enum class SensorTarget { kTurnAware, kEndKeyframe, kSegmentMean };

struct SensorTargetOptions {
  SensorTarget target = SensorTarget::kTurnAware;
  double turn_rate_dps = 10;
  Status Check() const;
};

// Degrees per second the route turned through segment s while taught; 0
// where its timing is unknown (a route taught from stills).
double TaughtTurnRate(const std::vector<KeyframeMeta>& meta, int s);
// Whether segment s was taught turning on the spot: faster than
// options.turn_rate_dps. One test for the targets (kTurnAware) and the
// repeat engine's reach tests, so both count the same segments.
bool TaughtTurningOnTheSpot(const std::vector<KeyframeMeta>& meta, int s, const SensorTargetOptions& options);
// Metres per second the altimeter climbed or descended through segment s
// while taught (unsigned); 0 where its timing is unknown.
double TaughtClimbRate(const std::vector<KeyframeMeta>& meta, int s);
// How long the teacher took over each segment (seconds, from the keyframes'
// stamps); as stored, so a clockless or crafted route's entries may be 0,
// negative or not finite (SegmentTracker then uses its fixed split there).
std::vector<double> TaughtSegmentSeconds(const std::vector<KeyframeMeta>& meta);
// Each keyframe's taught altitude, as stored (SegmentTracker skips a
// segment with one that is not finite).
std::vector<double> TaughtHeights(const std::vector<KeyframeMeta>& meta);
// ... and compass heading, likewise.
std::vector<double> TaughtHeadings(const std::vector<KeyframeMeta>& meta);

struct SensorTargets {
  double heading_deg = 0;  // psi_0
  double altitude_m = 0;   // Z_0
};
// psi_0 and Z_0 for segment s (0 <= s < meta.size() - 1).
SensorTargets SegmentSensorTargets(const std::vector<KeyframeMeta>& meta, int s, const SensorTargetOptions& options);

}  // namespace retrace

#pragma once

#include "retrace/core/status.h"
#include "retrace/navigator/frame_normalizer.h"
#include "retrace/navigator/ground_velocity_loop.h"
#include "retrace/navigator/velocity_loop.h"
#include "retrace/repeat/repeat_engine.h"
#include "retrace/route/teach_recorder.h"

namespace retrace {

// Everything the Navigator (navigator.h) is made of, with the components'
// documented defaults.
struct NavigatorOptions {
  TeachOptions teach;
  RepeatOptions repeat;
  RouteLoadOptions load;
  VelocityGains gains;
  GroundVelocityLoopOptions ground_velocity;
  FrameNormalizerOptions frames;
  // Telemetry further than this (seconds) from the frame's stamp counts as
  // missing: the vehicle hovers rather than fly on a stale heading. The
  // AR.Drone's navdata comes at 15-200 Hz and its camera at 20 Hz, so 0.5 s
  // is several missed readings.
  double max_telemetry_age_s = 0.5;
  // Lost (neither tracking nor finished) for longer than this (seconds of
  // frame stamps), the repeat hovers over the ground and goes on searching
  // the route, rather than fly on blind at the engine's lost speed
  // (RepeatEngine: the taught heading, whatever the view). Issue 19's
  // safety rule, once the MAVLink gate's: in the navigator, every vehicle
  // (the simulator, `retrace fly`, the ROS node) flies the same rule. The
  // engine's short blind stretches (a few frames without matches, a
  // turn's end keyframe seen late) stay well within it.
  double hover_when_lost_s = 3.0;
  Status Check() const;
};

}  // namespace retrace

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
  Status Check() const;
};

}  // namespace retrace

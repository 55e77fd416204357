#pragma once

#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/route/route_store.h"

namespace retrace {

// What a repeat needs of one keyframe besides its features.
struct KeyframeMeta {
  double timestamp = 0;    // seconds, the teach clock
  double heading_deg = 0;  // magnetometer, compass degrees
  double altitude_m = 0;   // altimeter
  // Mean grey level of the keyframe's thumbnail, for exposure
  // compensation; 0 = unknown (no thumbnail, or one that does not decode).
  double mean_intensity = 0;
};

// A taught route in memory, ready to repeat.
struct LoadedRoute {
  RouteInfo info;
  KeyframeSet keyframes;
  std::vector<KeyframeMeta> meta;  // one per keyframe
  int size() const { return keyframes.size(); }
};

struct RouteLoadOptions {
  // Keyframes whose features are kept in memory. A longer route keeps the
  // others in its file and reads them when localization needs them
  // (KeyframeSet::Load): tracking looks at 4 keyframes, a global
  // localization at up to 12 (3 candidates and their neighbours), so 24
  // holds both with room to spare while a 1000-keyframe route costs the
  // memory of 24, not 60 MB. 0 = keep every keyframe in memory.
  int cache_keyframes = 24;
  Status Check() const;
};

// Reads and checks every keyframe of a route file (a corrupt record fails
// here, not in flight), keeping their metadata and as many of their
// features as `options` says. A route of fewer than 2 keyframes (no
// segment) is refused with a message.
Status LoadRoute(const std::string& path, LoadedRoute* route, const RouteLoadOptions& options = {});

}  // namespace retrace

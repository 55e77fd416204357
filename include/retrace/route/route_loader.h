#pragma once

#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/route/route_store.h"

namespace retrace {

// A taught route in memory, ready to repeat.
struct LoadedRoute {
  RouteInfo info;
  KeyframeSet keyframes;
  std::vector<KeyframeMeta> meta;  // one per keyframe
  // The keyframe index for global localization: the one stored with the
  // route, or built here (RouteLoadOptions::build_index).
  KeyframeIndex index;
  // What the load did that a user may want to know (an index built and
  // cached, or not cached and why; an old route upgraded).
  std::vector<std::string> notes;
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
  // The keyframe index: restored from the route when it stores one made
  // with these options, else built (1.8 s at 100 keyframes, 20 s at
  // 10 000) and, with cache_index, stored in the route file for the next
  // start (a route file that cannot be written is only noted).
  bool build_index = true;
  KeyframeIndexOptions index;
  bool cache_index = true;
  Status Check() const;
};

// Reads a route file for repeat: every keyframe's metadata in one query,
// the features of as many keyframes as `options` says (each read once; a
// corrupt record fails here, not in flight), and the keyframe index. A
// route of fewer than 2 keyframes (no segment) is refused with a message.
// A route taught before schema 2 gets each keyframe's brightness from its
// thumbnail, and is upgraded in place when its index is cached.
Status LoadRoute(const std::string& path, LoadedRoute* route, const RouteLoadOptions& options = {});

}  // namespace retrace

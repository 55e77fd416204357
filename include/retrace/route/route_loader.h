#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/heading/heading_cue.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/route/route_store.h"

namespace retrace {

// The heading cues a route stores (one per keyframe, schema 3), read from
// the file when a repeat asks for one: 32 KB each at 640x360, so a route
// keeps none in memory but the last few asked for. Not thread-safe.
class RouteHeadingCues {
 public:
  using Reader = std::function<Status(int keyframe, std::vector<std::uint8_t>* bytes)>;
  RouteHeadingCues() = default;
  // The route's cues, read through `reader`.
  explicit RouteHeadingCues(Reader reader) : reader_(std::move(reader)) {}
  bool available() const { return static_cast<bool>(reader_); }
  // Keyframe k's cue, decoded for `options`; the pointer stays valid until
  // kCached other keyframes were asked for. NotFound (none for k),
  // CorruptData (damaged), FailedPrecondition (made with other options).
  Status Get(int keyframe, const ImageShiftOptions& options, const ImageCue** cue) const;

  static constexpr std::size_t kCached = 4;

 private:
  Reader reader_;
  mutable std::deque<std::pair<int, ImageCue>> cached_;  // newest first
  mutable ImageShiftOptions cached_options_;             // what cached_ was decoded for
};

// A taught route in memory, ready to repeat.
struct LoadedRoute {
  RouteInfo info;
  KeyframeSet keyframes;
  std::vector<KeyframeMeta> meta;  // one per keyframe
  // The keyframe index for global localization: the one stored with the
  // route, or built here (RouteLoadOptions::build_index).
  KeyframeIndex index;
  RouteHeadingCues heading_cues;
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
// thumbnail, and is upgraded in place when its index is cached. Heading
// cues are counted, not read (RouteHeadingCues reads them when asked); a
// route without them is noted.
Status LoadRoute(const std::string& path, LoadedRoute* route, const RouteLoadOptions& options = {});

}  // namespace retrace

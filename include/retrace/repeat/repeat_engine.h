#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/control/funnel_lane.h"
#include "retrace/core/status.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/segment_localizer.h"
#include "retrace/localization/sequential_localizer.h"
#include "retrace/route/route_store.h"
#include "retrace/route/teach_recorder.h"

namespace retrace {

// A taught route in memory, ready to repeat.
struct LoadedRoute {
  RouteInfo info;
  KeyframeSet keyframes;
  std::vector<double> heading_deg;  // per keyframe
  std::vector<double> altitude_m;
  std::vector<double> timestamp;
};

// Reads every keyframe of a route file. A route of fewer than 2 keyframes
// (no segment) is refused with a message.
Status LoadRoute(const std::string& path, LoadedRoute* route);

enum class RepeatState {
  kTracking,      // localized in a window around the current segment
  kRelocalizing,  // localizing over the whole route (start, or lost too long)
  kLost,          // too few matches: flying on the taught heading and height
  kFinished,      // reached the last keyframe: stop
};
const char* RepeatStateName(RepeatState state);

struct RepeatOptions {
  // How segments are scored. retrace's default is its inlier count with the
  // sequential filter; the paper's configuration is kMethodIII with
  // sequential = false.
  LocalizerOptions localizer = [] {
    LocalizerOptions o;
    o.method = LocalizationMethod::kInlierCount;
    return o;
  }();
  bool sequential = true;
  // At a 20 Hz camera the vehicle stays in its segment for many frames, so
  // the motion model favours staying (the localization eval, one query per
  // segment, uses SequentialOptions' own even split).
  SequentialOptions sequential_options = [] {
    SequentialOptions o;
    o.stay = 0.8;
    o.advance = 0.18;
    o.skip = 0.01;
    o.back = 0.01;
    return o;
  }();
  // Window of segments around the current one (Section 7: "segments 4, 5
  // and 6" when at 5, i.e. radius 1: 3-4 keyframes).
  int window_radius = 1;
  // Keyframe index for global (re)localization; built when the route loads.
  KeyframeIndexOptions index;
  FunnelLaneOptions control;
  // Lost handling: fewer surviving matches with the segment's end keyframe
  // than this makes the frame "lost" (6: on the gardens-point walk repeated
  // from the other side of the path, 12 left 40 % of frames lost while 5-6
  // tracked 99 % of them within one segment); after relocalize_after_lost_frames
  // lost frames in a row, localize over the whole route again.
  int min_matches = 6;
  int relocalize_after_lost_frames = 10;
  // Forward speed: cruise when the match count is at least
  // confident_matches, down to min_speed at min_matches and when lost; 0 at
  // the end of the route.
  double cruise_speed_mps = 0.6;
  double min_speed_mps = 0.1;
  int confident_matches = 40;
  // Speed factor cos(min(turn_slowdown x heading error, 90 degrees)): 3
  // halves the speed at a 20-degree correction and stops the vehicle to
  // turn beyond 30. 0 = never slow down.
  double turn_slowdown = 3;
  // A keyframe is reached when the mean size ratio of the
  // matched features (current / keyframe) reaches this for reach_frames
  // frames in a row: features grow as the vehicle approaches and equal the
  // keyframe's at its position. Reaching the final keyframe ends the route.
  double reach_size_ratio = 0.97;
  int reach_frames = 2;
  // Within the route, reaching a segment's end keyframe this way also
  // advances to the next segment (localization alone lags where the route
  // turns on the spot, since the next keyframes look elsewhere).
  bool advance_on_reach = true;
  // Hysteresis against flicker at segment boundaries: while tracking, the
  // estimate moves back to an earlier segment only after the localizer has
  // preferred it this many frames in a row (a real setback, such as the
  // paper's collision, persists; boundary noise does not).
  int backtrack_frames = 3;
  Status Check() const;
};

struct RepeatStep {
  Status status;  // not OK: this frame could not be used; the command is "hold"
  RepeatState state = RepeatState::kRelocalizing;
  int segment = -1;
  bool relocalized = false;  // this frame ran a global localization
  std::vector<int> candidates;
  std::vector<double> scores;
  double entropy = 0;
  // Algorithm 2 counts with the segment's two keyframes.
  MatchFilterStats start_matches;
  MatchFilterStats end_matches;
  double size_ratio = 0;  // mean current / end-keyframe feature size
  FunnelLaneCommand control;
  double desired_heading_deg = 0;
  double desired_height_m = 0;
  double forward_speed_mps = 0;
  double extract_milliseconds = 0;
  double localize_milliseconds = 0;
  double total_milliseconds = 0;
};

// Algorithm 3 of the seed paper: localize, then steer by the funnel lane
// towards the end of the current segment, frame after frame. The same
// object serves the simulator, the offline replay and the ROS node. Not
// thread-safe.
class RepeatEngine {
 public:
  RepeatEngine();
  ~RepeatEngine();
  RepeatEngine(RepeatEngine&&) noexcept;
  RepeatEngine& operator=(RepeatEngine&&) noexcept;

  // Takes the route (moved in) and prepares the index.
  Status Load(LoadedRoute route, const RepeatOptions& options = {});
  // Starts a repeat run. Without a segment the first frame localizes over
  // the whole route (Algorithm 3, lines 4-6).
  Status Start(std::optional<int> start_segment = std::nullopt);
  // One frame: an 8-bit image of the taught resolution and its telemetry.
  RepeatStep Step(const cv::Mat& image, const Telemetry& telemetry);
  // Forces a global relocalization on the next frame.
  void Relocalize();

  const LoadedRoute& route() const;
  int segment_count() const;
  RepeatState state() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

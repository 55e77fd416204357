#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "retrace/control/funnel_lane.h"
#include "retrace/core/status.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/segment_localizer.h"
#include "retrace/localization/sequential_localizer.h"
#include "retrace/repeat/repeat_state.h"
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
  // Mean grey level of each keyframe's thumbnail (0 = no thumbnail), for
  // exposure compensation.
  std::vector<double> mean_intensity;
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
// here, not in flight), keeping their telemetry and as many of their
// features as `options` says. A route of fewer than 2 keyframes (no
// segment) is refused with a message.
Status LoadRoute(const std::string& path, LoadedRoute* route, const RouteLoadOptions& options = {});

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
// faster than turn_target_rate_dps and the mean elsewhere.
enum class SensorTarget { kTurnAware, kEndKeyframe, kSegmentMean };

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
  SensorTarget sensor_target = SensorTarget::kTurnAware;
  double turn_target_rate_dps = 10;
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
  // Where the route itself turns, keep the teacher's pace: a segment taught
  // turning at r degrees per second (keyframe headings over keyframe
  // timestamps) is flown at max(min_turn_speed_factor, 1 - r /
  // full_turn_rate_dps) of the speed. Keyframes of a turn lie close
  // together and the localizer needs a few frames per segment to move on,
  // so flying through them at cruise speed carries the vehicle wide of the
  // corner (seen in the simulator: 2 m and 7 m overshoots that the
  // distant-feature funnel lane never takes back). 0 = off.
  double full_turn_rate_dps = 30;
  double min_turn_speed_factor = 0.2;
  // A keyframe is reached when the mean size ratio of the
  // matched features (current / keyframe) reaches this for reach_frames
  // frames in a row: features grow as the vehicle approaches and equal the
  // keyframe's at its position. Reaching the final keyframe ends the route.
  double reach_size_ratio = 0.97;
  int reach_frames = 2;
  // ... judged only on at least this many matches: on a handful the mean
  // ratio is noise, and under changed light (few matches) a reach every
  // other frame once carried the estimate 36 segments ahead in 2 s.
  int reach_min_matches = 15;
  // Within the route, reaching a segment's end keyframe this way also
  // advances to the next segment (localization alone lags where the route
  // turns on the spot, since the next keyframes look elsewhere).
  bool advance_on_reach = true;
  // Exposure compensation: a frame whose mean grey level differs from the
  // end keyframe's (its thumbnail's) by more than exposure_tolerance is
  // scaled to match before features are extracted, the gain clamped to
  // [1 / max_exposure_gain, max_exposure_gain]. The Hessian response grows
  // with the square of the contrast, so a frame 25 % darker than at teach
  // loses almost half its response and many of its features at the same
  // threshold; BRIEF itself does not mind a gain. false = off.
  bool compensate_exposure = true;
  double exposure_tolerance = 0.05;
  double max_exposure_gain = 2.0;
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
  // The end keyframe's surviving matches, the features the funnel lane
  // steers by (the paper's Fig. 20): pixel positions in this frame and in
  // the keyframe, pairwise.
  std::vector<cv::Point2f> matched_points;
  std::vector<cv::Point2f> keyframe_points;
  FunnelLaneCommand control;
  double desired_heading_deg = 0;
  double desired_height_m = 0;
  double forward_speed_mps = 0;
  double exposure_gain = 1;  // applied to this frame before extraction
  double extract_milliseconds = 0;
  double localize_milliseconds = 0;
  double total_milliseconds = 0;
};

// Algorithm 3 of the seed paper: localize, then steer by the funnel lane
// towards the end of the current segment, frame after frame. The same
// object serves every vehicle through the Navigator (navigator/), which
// turns its desired heading and height into velocity set-points. Not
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
  int segment() const;  // the current segment; -1 before the first localization

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

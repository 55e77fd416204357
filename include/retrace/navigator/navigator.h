#pragma once

// The one navigator every vehicle flies: the simulator, `retrace teach` and
// `retrace repeat`, the ROS node. It holds the mode machine (idle / teach /
// repeat), keeps the newest telemetry with its stamp, brings each camera
// frame to the route's form (grey, the route's camera size), hands it to the
// TeachRecorder or the RepeatEngine, and turns the engine's desired heading
// and height into one velocity set-point. A frame it cannot use gets one
// policy everywhere: while repeating, hover (a zero command), with the
// reason in the result.
//
// This header is valid C++17 and includes only C++17-clean retrace headers:
// ROS 1's message headers do not compile as C++20, so the ROS adapter sees
// retrace through here. The options (navigator_options.h) are C++20; the
// ROS adapter builds them in a C++20 file of its own.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "retrace/core/status.h"
#include "retrace/core/telemetry.h"
#include "retrace/core/velocity_command.h"
#include "retrace/navigator/ground_velocity_loop.h"
#include "retrace/repeat/repeat_state.h"

namespace retrace {

struct NavigatorOptions;  // navigator_options.h

enum class NavigatorMode { kIdle, kTeaching, kRepeating };
// "idle", "teaching", "repeating".
const char* NavigatorModeName(NavigatorMode mode);

// The route being repeated, as an adapter needs to know it.
struct RepeatRouteSummary {
  int keyframes = 0;
  int segments = 0;
  int image_width = 0;  // the route's camera size: frames are brought to it
  int image_height = 0;
  double start_heading_deg = 0, start_altitude_m = 0;  // the first keyframe's
  double end_heading_deg = 0, end_altitude_m = 0;      // the last keyframe's
};

// What a finished teach holds.
struct TeachTotals {
  int frames = 0;     // offered
  int keyframes = 0;  // committed, the final one included
};

// The navigator's report on one frame.
struct FrameResult {
  // Not OK: the frame was not used; repeating, `command` is a hover: zero,
  // or, where the frame's heading and ground velocity were fresh, the
  // ground velocity loop holding the vehicle still over the ground.
  Status status;
  NavigatorMode mode = NavigatorMode::kIdle;
  bool has_command = false;  // repeating: send `command` to the vehicle
  VelocityCommand command;
  // The grey frame of the route's size the recorder or engine saw; it
  // shares the navigator's buffers, so it is valid until the next
  // OnFrame(): clone() it to keep it. Empty when the frame was refused.
  cv::Mat frame;
  double milliseconds = 0;  // the whole OnFrame()

  // Repeating (RepeatStep, flattened).
  RepeatState state = RepeatState::kRelocalizing;
  int segment = -1;
  // How long the repeat has been neither tracking nor finished, and
  // whether that made `command` a hover (NavigatorOptions::hover_when_lost_s;
  // desired_* and forward_speed_mps still say what the engine wanted).
  double lost_for_s = 0;
  bool hovering_lost = false;
  bool relocalized = false;  // this frame ran a global localization
  std::vector<int> candidates;
  std::vector<double> scores;
  double entropy = 0;
  int start_matches = 0, end_matches = 0;  // Algorithm 2's survivors with the segment's keyframes
  double size_ratio = 0;
  double expansion = 0;  // RepeatStep::expansion: where the near features sit against the end keyframe's
  // The end keyframe's matches the funnel lane steered by (the paper's
  // Fig. 20; RepeatOptions::steering says which), in `frame`'s pixels and
  // in the keyframe's, pairwise; empty while lost. Their count beside
  // end_matches shows when the steering fell back to every size's.
  std::vector<cv::Point2f> matched_points, keyframe_points;
  double desired_heading_deg = 0, desired_height_m = 0, forward_speed_mps = 0;
  bool hovering_climb = false;  // RepeatStep::hovering_climb: stopped for a climb taught on the spot
  // RepeatStep::odometer: the keyframe where the route last fixed the
  // vehicle's place (-1: none), the teacher's seconds flown since and
  // those taught from there to the end.
  int odometer_fix_keyframe = -1;
  double odometer_flown_s = 0, odometer_taught_to_end_s = 0;
  // Beside the taught path (+ = right), when the matches tell: in metres
  // (LateralCue::kGroundPlane) or as a fraction of the distance to the end
  // keyframe (kEpipole: it has no scale, so never in metres), and the
  // sideways speed that takes it back.
  std::optional<double> lateral_offset_m, lateral_offset_ratio;
  double lateral_speed_mps = 0;
  // The ground velocity loop's report: whether it acted, what it added to
  // `command`, the wind it holds against and the drift it takes back; all
  // 0 while it rests.
  GroundVelocityCorrection ground_velocity;
  // Why neither was read this frame ("none" when one was:
  // LateralRefusalName), so a log shows where the correction falls silent.
  const char* lateral_refusal = "not-judged";
  // What the sensor-bias estimator has learnt (0 while it is off): the
  // compass's and the altimeter's offsets that psi_0 and Z_0 are read on.
  double heading_bias_deg = 0, height_bias_m = 0;
  double visual_heading_correction_deg = 0, visual_height_correction_m = 0;
  // Where the heading's visual term came from ("funnel-lane", "sensors",
  // "image-cue": HeadingSourceName), and the whole-image cue's reading when
  // one was taken (keyframe -1: none this frame).
  const char* heading_source = "sensors";
  int heading_cue_keyframe = -1;
  double heading_cue_deg = 0, heading_cue_score = 0;
  bool heading_cue_confident = false;
  double heading_cue_milliseconds = 0;  // every cue reading of this frame
  double exposure_gain = 1;
  bool equalized = false;       // starved: its features came from the frame locally equalized (ExposureOptions)
  int keyframes_in_memory = 0;  // of a route read on demand (RouteLoadOptions::cache_keyframes)

  // Teaching (TeachStep).
  int keyframes = 0;
  bool keyframe_added = false;
  int keyframe_index = -1;
  const char* keyframe_reason = "";  // "first", "matches", "difference", "every-n", "end"
  int features = 0;
  double match_fraction = 0;
  double difference_rate = 0;
};

// Thread-safe: camera, telemetry and service callbacks may call in from
// different threads. Frames are processed one at a time. A frame's costly
// part (scaling, exposure, feature extraction) runs outside the lock the
// other calls take, so they wait only for the rest of it (matching,
// control, a keyframe's commit); a frame whose teach or repeat was stopped
// meanwhile is dropped with the reason. Telemetry has a lock of its own, so
// the heading and altitude callbacks never wait behind a frame.
class Navigator {
 public:
  Navigator();  // the library's documented defaults
  explicit Navigator(const NavigatorOptions& options);
  ~Navigator();
  Navigator(const Navigator&) = delete;
  Navigator& operator=(const Navigator&) = delete;

  // Says what is wrong with an option before any flight starts.
  Status Check() const;

  // Teach: frames go to a TeachRecorder writing `route_path`; `metadata` is
  // stored with the route (source, pilot, place ...).
  Status StartTeach(const std::string& route_path, bool overwrite,
                    const std::map<std::string, std::string>& metadata = {});
  // Commits the final keyframe and closes the file.
  Status StopTeach(TeachTotals* totals = nullptr);
  // Repeat: loads the route (outside the frame lock: a long route does not
  // hold frames up). Without a start segment the first frame localizes over
  // the whole route (Algorithm 3, lines 4-6).
  Status StartRepeat(const std::string& route_path, std::optional<int> start_segment = std::nullopt);
  Status StopRepeat();
  Status Relocalize();

  void OnHeading(double heading_deg, double stamp_s);
  void OnAltitude(double altitude_m, double stamp_s);
  // The velocity over the ground ahead and to the right, when the vehicle
  // has an estimate (Telemetry::forward_speed_mps, lateral_speed_mps; NaN
  // for an axis it has none in). Optional: a frame without a fresh,
  // plausible one (within max_telemetry_age_s, at most 50 m/s) is flown
  // without it, never refused; the ground velocity loop then rests.
  void OnGroundVelocity(double forward_mps, double lateral_mps, double stamp_s);
  // Heading and altitude, and the ground velocity when either part is a
  // number, at telemetry.timestamp.
  void OnTelemetry(const Telemetry& telemetry);
  // One camera frame (8-bit grey, BGR or BGRA, any size the route's camera
  // size can be fitted from) taken at stamp_s.
  FrameResult OnFrame(const cv::Mat& image, double stamp_s);

  NavigatorMode mode() const;
  // The route being repeated; nullopt when not repeating.
  std::optional<RepeatRouteSummary> repeat_route() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

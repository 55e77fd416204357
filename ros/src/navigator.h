// The retrace node's state machine, free of ROS so that it is tested on its
// own: idle, teaching (frames go to a TeachRecorder) or repeating (frames
// go to a RepeatEngine and come back as velocity set-points). Telemetry
// arrives on its own topics and is kept as the latest value with its stamp.
// Thread-safe: the ROS callbacks, the services and the worker thread all
// call in.
//
// This header is valid C++17 and includes no C++20 retrace header: ROS 1's
// message headers do not compile as C++20 (std::allocator<void>::rebind),
// so the node's translation units are C++17 and see retrace only through
// here.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "retrace/core/status.h"

namespace retrace::ros_adapter {

enum class Mode { kIdle, kTeaching, kRepeating };
const char* ModeName(Mode mode);

// What a node may tune; unset = the library's documented default
// (RepeatOptions, FunnelLaneOptions, TeachOptions, VelocityGains).
struct NavigatorOptions {
  std::optional<double> cruise_speed_mps;
  std::optional<double> eta1, eta2;
  std::optional<double> min_match_fraction;
  std::optional<double> yaw_gain_per_s, climb_gain_per_s;
  // Telemetry further than this (seconds) from the frame's stamp counts as
  // missing: the vehicle hovers rather than fly on a stale heading.
  double max_telemetry_age_s = 0.5;
};

struct FrameResult {
  Status status;  // not OK: the frame was not used; in repeat the command is "hover"
  Mode mode = Mode::kIdle;
  bool has_command = false;  // repeating: publish the command (zero = hover)
  double forward_mps = 0, vertical_mps = 0;
  double yaw_rate_dps = 0;  // compass: + = clockwise
  // Repeating.
  std::string state;  // RepeatStateName
  int segment = -1;
  std::vector<int> candidates;
  std::vector<double> scores;
  double entropy = 0;
  std::vector<cv::Point2f> matched_points, keyframe_points;  // Fig. 20
  // Teaching.
  int keyframes = 0;
  bool keyframe_added = false;
  double match_fraction = 0;
};

class Navigator {
 public:
  explicit Navigator(NavigatorOptions options = {});
  ~Navigator();
  Navigator(const Navigator&) = delete;
  Navigator& operator=(const Navigator&) = delete;

  // Says what is wrong with an option before any flight starts.
  Status Check() const;
  Status StartTeach(const std::string& route_path, bool overwrite);
  Status StopTeach();  // commits the final keyframe and closes the file
  Status StartRepeat(const std::string& route_path);
  Status StopRepeat();
  Status Relocalize();

  void OnHeading(double heading_deg, double stamp_s);
  void OnAltitude(double altitude_m, double stamp_s);
  // One camera frame (8-bit grey or BGR) taken at stamp_s.
  FrameResult OnFrame(const cv::Mat& image, double stamp_s);

  Mode mode() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace::ros_adapter

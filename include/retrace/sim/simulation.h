#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "retrace/core/status.h"
#include "retrace/navigator/navigator_options.h"
#include "retrace/sim/renderer.h"
#include "retrace/sim/route_drawing.h"
#include "retrace/sim/scenario.h"
#include "retrace/sim/vehicle.h"
#include "retrace/sim/verdict.h"
#include "retrace/sim/world.h"

namespace retrace::sim {

// Everything a simulated flight is made of. The navigator sees only the
// camera frames and the noisy sensors; ground truth is logged beside it.
// Teach and repeat fly through the same retrace::Navigator as a real
// vehicle (the ROS node, `retrace fly`), with `navigator`'s options.
struct SimOptions {
  WorldOptions world;
  CameraOptions camera;
  QuadrotorOptions vehicle;
  SensorOptions sensors;
  double frame_rate_hz = 20;  // simulated camera rate (the AR.Drone's feed)
  double teach_speed_mps = 1.0;
  NavigatorOptions navigator;
  double timeout_s = 900;
  // Frames kept with their matches for the report (the paper's Fig. 20),
  // spread evenly over the route's segments.
  int snapshots = 4;
  CompletionCriteria completion;
  Status Check() const;
};

struct Sample {  // one ground-truth record
  double time_s = 0;
  Vec3 position;
  double heading_deg = 0;
  int segment = -1;
  const char* state = "";
};

// The taught sample a repeat pose is measured against (its altitude and
// yaw errors): the nearest in position (3-D) and heading together. Where the
// taught path passes one place more than once (a climb or a turn on the
// spot, a route that crosses itself) the nearest point by horizontal
// distance alone is any of the passes, and the flight would be charged the
// height or heading of another one (docs/simulator.md, "Which taught pose a
// flight is measured against"). A heading difference counts
// `metres_per_radian`: small, so that it only chooses among samples at
// nearly one place. taught must not be empty.
std::size_t NearestTaughtPose(const std::vector<Sample>& taught, const Vec3& position, double heading_deg,
                              double metres_per_radian = 0.2);

struct TeachRun {
  Status status;
  int frames = 0;
  int keyframes = 0;
  std::vector<Sample> path;  // ground truth of the taught flight
  double render_ms = 0;      // median
  RouteShape route;          // of the waypoints the pilot flew
  Landscape landscape = Landscape::kMixed;
};

// The scripted pilot flies the world's waypoints while the navigator
// records the route, as in a real teach flight.
TeachRun SimulateTeach(const SimOptions& options, const std::string& route_path);

// Where the occluders of Scenario::kOccluders are at time t: boxes the size
// of people and vans crossing the taught path back and forth.
std::vector<Box> OccludersAt(const World& world, const std::vector<Sample>& taught, double t_s);

// What the navigator made of one repeat frame, beside the ground truth
// (repeat_steps.csv): why a flight went where it did.
struct StepTrace {
  int end_matches = 0;       // the size relation's (they judge the reach)
  int steering_matches = 0;  // those the funnel lane steered by (RepeatOptions::steering); 0 unless tracking
  double size_ratio = 0;
  double expansion = 0;  // RepeatStep::expansion (the reach test's where it reads it)
  double desired_heading_deg = 0, desired_height_m = 0, forward_speed_mps = 0;
  bool hovering_climb = false;     // FrameResult::hovering_climb
  int odometer_fix_keyframe = -1;  // FrameResult's odometer
  double odometer_flown_s = 0, odometer_taught_to_end_s = 0;
  const char* heading_source = "";
  double heading_cue_deg = 0;  // when read (heading_cue_read)
  bool heading_cue_read = false, heading_cue_confident = false;
  std::optional<double> lateral_offset_m;          // kGroundPlane's metres (FrameResult), when it read one
  std::optional<double> lateral_offset_ratio;      // kEpipole's d / a, when it read one
  double lateral_speed_mps = 0;                    // the sideways command
  const char* lateral_refusal = "not-judged";      // why neither was read (FrameResult)
  double heading_bias_deg = 0, height_bias_m = 0;  // the sensor-bias estimator's (0 while off)
  GroundVelocityCorrection ground_velocity;        // FrameResult's: what it added, the wind it learnt
  double exposure_gain = 1;                        // FrameResult's
  bool equalized = false;                          // FrameResult's: starved, so locally equalized
  double lost_for_s = 0;                           // FrameResult's
  bool hovering_lost = false;                      // FrameResult's: lost too long, so it hovered
};

struct Snapshot {  // one frame of the Fig. 20 strip
  double time_s = 0;
  int segment = -1;
  cv::Mat frame;  // grey, as the navigator saw it
  std::vector<cv::Point2f> matched_points, keyframe_points;
};
struct RepeatRun {
  Status status;
  Scenario scenario = Scenario::kNominal;
  // Completed by the honest definition (FlightVerdict): stopped at the
  // taught end, within the corridor all the way.
  bool completed = false;
  FlightVerdict verdict;
  double time_outside_1m_s = 0;  // cross-track above 1 m
  bool abandoned = false;        // ended beyond CompletionCriteria::abandon_beyond_m
  bool gave_up = false;          // ended hovering lost (CompletionCriteria::give_up_hovering_s)
  int hovering_lost_frames = 0;  // FrameResult::hovering_lost
  double time_s = 0;
  int frames = 0;
  double control_rate_hz = 0;  // frames processed per wall-clock second
  double step_ms = 0;          // median Navigator::OnFrame
  // Frames the navigator could not use (it hovered and said why): 0 in a
  // sound flight; the first reason is kept.
  int unusable_frames = 0;
  std::string first_unusable_reason;
  // Frames whose heading the whole-image cue steered (RepeatStep::heading_source).
  int image_cue_frames = 0;
  double cross_track_mean_m = 0, cross_track_p95_m = 0, cross_track_max_m = 0;
  double altitude_rms_m = 0;
  double yaw_error_mean_deg = 0;
  double yaw_rms_deg = 0;
  // From the disturbance (the start, or the collision) until tracking within
  // 1 m and 10 degrees of the taught path for a second; 0 = never.
  double recovery_s = 0;
  double render_fps = 0;  // frames rendered per wall-clock second of rendering
  std::vector<Sample> path;
  std::vector<StepTrace> steps;  // per frame, beside `path`
  // Per frame, against the nearest point of the taught path.
  std::vector<double> cross_track_m, altitude_error_m, yaw_error_deg;
  // Beside the nearest taught point, + = right of its heading.
  std::vector<double> signed_offset_m;
  std::vector<Snapshot> snapshots;
};

// Runs the navigator in the loop: render, read the sensors, OnFrame(),
// command the vehicle.
RepeatRun SimulateRepeat(const SimOptions& options, const std::string& route_path, const std::vector<Sample>& taught,
                         Scenario scenario);

}  // namespace retrace::sim

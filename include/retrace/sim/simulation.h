#pragma once

#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/repeat/repeat_engine.h"
#include "retrace/route/teach_recorder.h"
#include "retrace/sim/renderer.h"
#include "retrace/sim/vehicle.h"
#include "retrace/sim/world.h"

namespace retrace::sim {

// Everything a simulated flight is made of. The navigator sees only the
// camera frames and the noisy sensors; ground truth is logged beside it.
struct SimOptions {
  WorldOptions world;
  CameraOptions camera;
  QuadrotorOptions vehicle;
  SensorOptions sensors;
  double frame_rate_hz = 20;  // simulated camera rate (the AR.Drone's feed)
  double teach_speed_mps = 1.0;
  TeachOptions teach;
  RepeatOptions repeat;
  // Gains from the engine's desired heading / height to the inner loop's
  // yaw rate and climb rate.
  double yaw_gain_per_s = 1.5;
  double climb_gain_per_s = 1.0;
  double timeout_s = 900;
  Status Check() const;
};

struct Sample {  // one ground-truth record
  double time_s = 0;
  Vec3 position;
  double heading_deg = 0;
  int segment = -1;
  const char* state = "";
};

struct TeachRun {
  Status status;
  int frames = 0;
  int keyframes = 0;
  std::vector<Sample> path;  // ground truth of the taught flight
  double render_ms = 0;      // median
};

// The scripted pilot flies the world's waypoints and records the route
// through the same TeachRecorder a real flight uses.
TeachRun SimulateTeach(const SimOptions& options, const std::string& route_path);

enum class Scenario {
  kNominal,      // start where teach started
  kStartOffset,  // 1 m right, 0.5 m up, 20 degrees yaw
  kKidnapped,    // start mid-route, segment unknown
  kCollision,    // a 90-degree yaw kick mid-route (the paper's second video)
};
const char* ScenarioName(Scenario scenario);

struct RepeatRun {
  Status status;
  Scenario scenario = Scenario::kNominal;
  bool completed = false;  // reached the end of the last segment
  double time_s = 0;
  int frames = 0;
  double control_rate_hz = 0;  // frames processed per wall-clock second
  double step_ms = 0;          // median engine step
  double cross_track_mean_m = 0, cross_track_p95_m = 0, cross_track_max_m = 0;
  double altitude_rms_m = 0;
  double yaw_error_mean_deg = 0;
  double recovery_s = 0;  // after the disturbance, until back within 1 m of the path
  std::vector<Sample> path;
  std::vector<double> cross_track_m;
};

// Runs the repeat engine in the loop: render, Step(), command the vehicle.
RepeatRun SimulateRepeat(const SimOptions& options, const std::string& route_path,
                         const std::vector<Sample>& taught, Scenario scenario);

}  // namespace retrace::sim

#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/sim/renderer.h"
#include "retrace/sim/vehicle.h"
#include "retrace/sim/world.h"

namespace retrace::sim {

// What a repeat flight faces that its teach did not (issue 18, part 3).
enum class Scenario {
  kNominal,      // start where teach started
  kStartOffset,  // 1 m right, 0.5 m up, 20 degrees yaw
  kKidnapped,    // start mid-route, segment unknown
  kCollision,    // a 90-degree yaw kick mid-route (the paper's second video)
  kLighting,     // the sun moved and the exposure darker than at teach
  kOccluders,    // people and vans crossing the route in front of the camera
  kDusk,         // 50 % darker, the sun 150 degrees round and low
  kHaze,         // visibility 60 m instead of 420 m
  kPoorCamera,   // sensor noise, motion blur and auto-exposure hunting
  kWind,         // a 1 m/s cross wind with gusts: at most 2 m/s
  kSensorDrift,  // magnetometer 15 degrees off, altimeter drifting 0.5 m/min
  kSlowCamera,   // 10 frames a second instead of the teach's 20
  kFaster,       // repeated at 1.5 times the teach's speed
  kFarOffset,    // start 3 m right and 45 degrees off in yaw
};
inline constexpr Scenario kAllScenarios[] = {
    Scenario::kNominal,     Scenario::kStartOffset, Scenario::kKidnapped, Scenario::kCollision,  Scenario::kLighting,
    Scenario::kOccluders,   Scenario::kDusk,        Scenario::kHaze,      Scenario::kPoorCamera, Scenario::kWind,
    Scenario::kSensorDrift, Scenario::kSlowCamera,  Scenario::kFaster,    Scenario::kFarOffset};
// "nominal", "start-offset", "kidnapped", "collision", "lighting",
// "occluders", "dusk", "haze", "poor-camera", "wind", "sensor-drift",
// "slow-camera", "faster", "far-offset".
const char* ScenarioName(Scenario scenario);
bool ParseScenario(const std::string& name, Scenario* scenario);
// The names, comma-separated (for help texts and errors).
std::string ScenarioNames();

// A camera worse than the teach's (Scenario::kPoorCamera): more sensor
// noise, blur from the vehicle's own motion during the exposure, and an
// auto-exposure that hunts (a slow oscillating gain that saturates).
struct CameraEffects {
  double noise_sigma = 0;     // grey levels, on top of CameraOptions'
  double exposure_s = 0;      // motion blur: the shutter stays open this long
  double jitter_blur_px = 0;  // airframe vibration: a blur this long, any direction
  double gain_amplitude = 0;  // auto-exposure hunting: gain 1 +- this
  double gain_period_s = 4;
  bool any() const { return noise_sigma > 0 || exposure_s > 0 || jitter_blur_px > 0 || gain_amplitude > 0; }
  Status Check() const;
};
// Degrades a rendered grey frame as CameraEffects says, for a vehicle in
// `state` at time t_s seen through a camera of `focal_px`.
void ApplyCameraEffects(const CameraEffects& effects, const QuadrotorState& state, double t_s, double focal_px,
                        std::mt19937_64* random, cv::Mat* grey);

// Everything a scenario changes, as data: SimulateRepeat applies these.
struct ScenarioConditions {
  // The start, relative to the taught start (metres right and up, degrees
  // clockwise), or from the middle of the route with the segment unknown.
  double start_right_m = 0, start_up_m = 0, start_yaw_deg = 0;
  bool kidnapped = false;
  // A yaw kick at this fraction of the taught flight's time (< 0: none).
  double kick_at_fraction = -1, kick_deg = 0;
  std::optional<Lighting> lighting;
  bool occluders = false;
  CameraEffects camera;
  Vec3 wind;
  double gust_mps = 0, max_gust_mps = 0;
  double heading_bias_deg = 0, altitude_drift_mps = 0;
  double frame_rate_hz = 0;  // 0: the teach's
  double speed_factor = 1;   // of the repeat's cruise speed
  // Recovery is timed from the start (a disturbed start) or from the kick.
  bool disturbed_at_start = false;
};
ScenarioConditions ConditionsOf(Scenario scenario);

// The light a repeat under Scenario::kLighting sees: some hours later, the
// sun 60 degrees further round and lower (35 degrees), the exposure 25 %
// darker. (With the sun 120 degrees round at 25 degrees, the shading of
// every slope changes and the repeat loses the route: see docs/simulator.md.)
Lighting ChangedLighting();
// Scenario::kDusk: half the exposure, the sun 150 degrees round at 8 degrees.
Lighting DuskLighting();

}  // namespace retrace::sim

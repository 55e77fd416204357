#include "retrace/sim/scenario.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/core/angles.h"

namespace retrace::sim {

const char* ScenarioName(Scenario scenario) {
  switch (scenario) {
    case Scenario::kNominal: return "nominal";
    case Scenario::kStartOffset: return "start-offset";
    case Scenario::kKidnapped: return "kidnapped";
    case Scenario::kCollision: return "collision";
    case Scenario::kLighting: return "lighting";
    case Scenario::kOccluders: return "occluders";
    case Scenario::kDusk: return "dusk";
    case Scenario::kHaze: return "haze";
    case Scenario::kPoorCamera: return "poor-camera";
    case Scenario::kWind: return "wind";
    case Scenario::kSensorDrift: return "sensor-drift";
    case Scenario::kSlowCamera: return "slow-camera";
    case Scenario::kFaster: return "faster";
    case Scenario::kFarOffset: return "far-offset";
  }
  return "unknown";
}

bool ParseScenario(const std::string& name, Scenario* scenario) {
  for (Scenario s : kAllScenarios) {
    if (name == ScenarioName(s)) {
      *scenario = s;
      return true;
    }
  }
  return false;
}

std::string ScenarioNames() {
  std::string names;
  for (Scenario s : kAllScenarios) names += (names.empty() ? "" : ", ") + std::string(ScenarioName(s));
  return names;
}

Lighting ChangedLighting() {
  Lighting lighting;
  lighting.sun_azimuth_deg = WrapDegrees360(lighting.sun_azimuth_deg + 60);
  lighting.sun_elevation_deg = 35;
  lighting.brightness = 0.75;
  return lighting;
}

Lighting DuskLighting() {
  Lighting lighting;
  lighting.sun_azimuth_deg = WrapDegrees360(lighting.sun_azimuth_deg + 150);
  lighting.sun_elevation_deg = 8;
  lighting.brightness = 0.5;
  return lighting;
}

ScenarioConditions ConditionsOf(Scenario scenario) {
  ScenarioConditions c;
  // The collision's disturbance is the kick; the others' is the start.
  c.disturbed_at_start = scenario != Scenario::kNominal && scenario != Scenario::kCollision;
  switch (scenario) {
    case Scenario::kNominal: break;
    case Scenario::kStartOffset:
      c.start_right_m = 1;
      c.start_up_m = 0.5;
      c.start_yaw_deg = 20;
      break;
    case Scenario::kKidnapped: c.kidnapped = true; break;
    case Scenario::kCollision:
      c.kick_at_fraction = 0.4;
      c.kick_deg = 90;
      break;
    case Scenario::kLighting: c.lighting = ChangedLighting(); break;
    case Scenario::kOccluders: c.occluders = true; break;
    case Scenario::kDusk: c.lighting = DuskLighting(); break;
    case Scenario::kHaze:
      c.lighting = Lighting{};
      c.lighting->visibility_m = 60;
      break;
    case Scenario::kPoorCamera:
      c.camera.noise_sigma = 4;
      c.camera.exposure_s = 0.02;
      c.camera.jitter_blur_px = 1.5;
      c.camera.gain_amplitude = 0.3;
      break;
    case Scenario::kWind:
      c.wind = {0.7, 0.7, 0};  // 1 m/s from the south-west
      c.gust_mps = 1.0;
      c.max_gust_mps = 1.0;
      break;
    case Scenario::kSensorDrift:
      c.heading_bias_deg = 15;
      c.altitude_drift_mps = 0.5 / 60;
      break;
    case Scenario::kSlowCamera: c.frame_rate_hz = 10; break;
    case Scenario::kFaster: c.speed_factor = 1.5; break;
    case Scenario::kFarOffset:
      c.start_right_m = 3;
      c.start_yaw_deg = 45;
      break;
  }
  return c;
}

Status CameraEffects::Check() const {
  for (double v : {noise_sigma, exposure_s, jitter_blur_px, gain_amplitude}) {
    if (!(v >= 0 && v < 100)) return Status::InvalidArgument("camera effects: must be in [0, 100)");
  }
  if (!(gain_amplitude < 1)) return Status::InvalidArgument("camera effects: gain_amplitude must be < 1");
  if (!(gain_period_s > 0.1 && gain_period_s < 1e4)) return Status::InvalidArgument("camera effects: gain period");
  return Status::Ok();
}

namespace {

// A line kernel along (dx, dy) pixels: the smear of a point during the
// exposure.
void Smear(double dx, double dy, cv::Mat* grey) {
  const double length = std::hypot(dx, dy);
  if (length < 0.5) return;
  const int half = static_cast<int>(std::ceil(length / 2));
  cv::Mat kernel = cv::Mat::zeros(2 * half + 1, 2 * half + 1, CV_32F);
  const cv::Point2d centre(half, half), along(dx / 2, dy / 2);
  cv::line(kernel, centre - along, centre + along, cv::Scalar(1.0), 1, cv::LINE_AA);
  const double sum = cv::sum(kernel)[0];
  if (sum <= 0) return;
  kernel /= sum;
  cv::filter2D(*grey, *grey, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
}

}  // namespace

void ApplyCameraEffects(const CameraEffects& effects, const QuadrotorState& state, double t_s, double focal_px,
                        std::mt19937_64* random, cv::Mat* grey) {
  if (!effects.any() || grey->empty()) return;
  std::uniform_real_distribution<double> unit(0, 1);
  // Yawing sweeps the image sideways at focal * rate; vibration adds a
  // short smear in any direction.
  const double sweep_px = state.yaw_rate_dps * M_PI / 180 * focal_px * effects.exposure_s;
  const double jitter_angle = 2 * M_PI * unit(*random);
  Smear(sweep_px + effects.jitter_blur_px * std::cos(jitter_angle), effects.jitter_blur_px * std::sin(jitter_angle),
        grey);
  const double gain = 1 + effects.gain_amplitude * std::sin(2 * M_PI * t_s / effects.gain_period_s);
  cv::Mat level;
  grey->convertTo(level, CV_16S, gain);
  if (effects.noise_sigma > 0) {
    cv::Mat noise(grey->size(), CV_16S);
    cv::RNG rng((*random)());
    rng.fill(noise, cv::RNG::NORMAL, 0, effects.noise_sigma);
    level += noise;
  }
  level.convertTo(*grey, CV_8U);  // saturates, as an over-exposed sensor does
}

}  // namespace retrace::sim

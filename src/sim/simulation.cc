#include "retrace/sim/simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string_view>

#include "retrace/core/angles.h"
#include "retrace/core/statistics.h"
#include "retrace/navigator/navigator.h"

namespace retrace::sim {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

Status SimOptions::Check() const {
  Status status = world.Check();
  if (status.ok()) status = camera.Check();
  if (status.ok()) status = vehicle.Check();
  if (status.ok()) status = navigator.Check();
  if (!status.ok()) return status.WithContext("simulator");
  if (!(frame_rate_hz >= 1 && frame_rate_hz <= 200))
    return Status::InvalidArgument("simulator: frame_rate_hz in [1, 200]");
  if (!(teach_speed_mps > 0) || !(timeout_s > 0))
    return Status::InvalidArgument("simulator: speeds and timeout must be > 0");
  if (snapshots < 0 || snapshots > 32) return Status::InvalidArgument("simulator: snapshots must be in [0, 32]");
  if (!(sensors.ground_speed_noise_mps >= 0 && sensors.ground_speed_noise_mps <= 10) ||
      !(sensors.ground_speed_scale > 0 && sensors.ground_speed_scale <= 10)) {
    return Status::InvalidArgument("simulator: ground speed noise must be in [0, 10] m/s and its scale in (0, 10]");
  }
  return completion.Check();
}

std::size_t NearestTaughtPose(const std::vector<Sample>& taught, const Vec3& position, double heading_deg,
                              double metres_per_radian) {
  std::size_t best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < taught.size(); ++i) {
    const Vec3& p = taught[i].position;
    const double turn = AngleDifferenceDegrees(heading_deg, taught[i].heading_deg) * M_PI / 180 * metres_per_radian;
    const double d2 = (p.x - position.x) * (p.x - position.x) + (p.y - position.y) * (p.y - position.y) +
                      (p.z - position.z) * (p.z - position.z) + turn * turn;
    if (d2 < best_d2) {
      best_d2 = d2;
      best = i;
    }
  }
  return best;
}

std::vector<Box> OccludersAt(const World& world, const std::vector<Sample>& taught, double t_s) {
  std::vector<Box> boxes;
  if (taught.size() < 2) return boxes;
  // Where along the taught path each one crosses, its size (half extents:
  // people 0.3 x 0.3 x 0.9 m, vans 1.0 x 2.2 x 1.1 m), speed and phase.
  struct Crossing {
    double fraction, half_x, half_y, half_z, amplitude_m, period_s, phase;
  };
  constexpr Crossing kCrossings[] = {{0.15, 0.3, 0.3, 0.9, 3, 7, 0.0},
                                     {0.35, 1.0, 2.2, 1.1, 6, 11, 1.3},
                                     {0.55, 0.3, 0.3, 0.9, 3, 6, 2.1},
                                     {0.7, 0.3, 0.3, 0.9, 2.5, 5, 0.7},
                                     {0.85, 1.0, 2.2, 1.1, 6, 12, 2.8}};
  for (const Crossing& c : kCrossings) {
    const Sample& at = taught[static_cast<std::size_t>(c.fraction * static_cast<double>(taught.size() - 1))];
    const double psi = at.heading_deg * M_PI / 180;
    const double offset = c.amplitude_m * std::sin(2 * M_PI * t_s / c.period_s + c.phase);
    Box box;
    box.centre.x = at.position.x + offset * std::cos(psi);  // across the path
    box.centre.y = at.position.y - offset * std::sin(psi);
    box.half_size = {c.half_x, c.half_y, c.half_z};
    box.centre.z = world.TerrainHeight(box.centre.x, box.centre.y) + c.half_z;
    box.yaw_deg = -at.heading_deg;
    box.shade = static_cast<float>(0.8 + 0.1 * c.phase);
    boxes.push_back(box);
  }
  return boxes;
}

namespace {

// What a teach and a repeat flight share: the world, its camera, the
// vehicle and its sensors, and the navigator flying it.
class Flight {
 public:
  Status Init(const SimOptions& options) {
    options_ = options;
    Status status = options.Check();
    if (!status.ok()) return status;
    world_ = std::make_unique<World>(options.world);
    if (!world_->status().ok()) return world_->status();
    status = renderer_.Init(*world_, options.camera);
    if (!status.ok()) return status;
    vehicle_ = std::make_unique<Quadrotor>(world_.get(), options.vehicle);
    sensors_ = Sensors(options.sensors);
    navigator_ = std::make_unique<Navigator>(options.navigator);
    return navigator_->Check();
  }
  double dt() const { return 1.0 / options_.frame_rate_hz; }
  const World& world() const { return *world_; }
  Renderer& renderer() { return renderer_; }
  Quadrotor& vehicle() { return *vehicle_; }
  Navigator& navigator() { return *navigator_; }
  double render_ms() const { return render_ms_; }
  void SetCameraEffects(const CameraEffects& effects) { effects_ = effects; }

  // One camera period at time t: render what the vehicle sees, read its
  // sensors, and give both to the navigator, as a real vehicle's drivers do.
  FrameResult Sense(double t, const std::vector<Box>& occluders, Status* render_status) {
    const QuadrotorState& s = vehicle_->state();
    const auto render_start = Clock::now();
    *render_status = renderer_.Render({s.position, s.heading_deg}, &frame_, nullptr, occluders);
    render_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - render_start).count();
    if (!render_status->ok()) return {};
    ApplyCameraEffects(effects_, s, t, renderer_.focal_px(), &effects_random_, &frame_);
    double heading = 0, altitude = 0;
    sensors_.Read(s, dt(), &heading, &altitude);
    Telemetry telemetry{t, heading, altitude};
    sensors_.ReadGroundVelocity(s, &telemetry.forward_speed_mps, &telemetry.lateral_speed_mps);
    navigator_->OnTelemetry(telemetry);
    return navigator_->OnFrame(frame_, t);
  }

 private:
  SimOptions options_;
  std::unique_ptr<World> world_;
  Renderer renderer_;
  std::unique_ptr<Quadrotor> vehicle_;
  Sensors sensors_;
  std::unique_ptr<Navigator> navigator_;
  cv::Mat frame_;
  double render_ms_ = 0;
  CameraEffects effects_;
  std::mt19937_64 effects_random_{17};
};

// The taught sample a scenario's repeat starts beside.
std::size_t StartSample(const std::vector<Sample>& taught, const ScenarioConditions& conditions) {
  return conditions.kidnapped ? taught.size() / 2 : 0;
}

// Where a scenario starts the repeat.
QuadrotorState RepeatStart(const std::vector<Sample>& taught, const ScenarioConditions& conditions) {
  QuadrotorState start;
  const Sample& from = taught[StartSample(taught, conditions)];
  start.position = from.position;
  start.heading_deg = from.heading_deg;
  const double psi = start.heading_deg * M_PI / 180;
  start.position.x += conditions.start_right_m * std::cos(psi);
  start.position.y -= conditions.start_right_m * std::sin(psi);
  start.position.z += conditions.start_up_m;
  start.heading_deg = WrapDegrees360(start.heading_deg + conditions.start_yaw_deg);
  return start;
}

// The repeat's options under a scenario: its wind, sensors, camera rate and
// speed.
SimOptions RepeatOptions(SimOptions options, const ScenarioConditions& conditions) {
  // The scenario's wind comes on top of the caller's, and its gust cap, if
  // it has one, is the one that holds.
  options.vehicle.wind.x += conditions.wind.x;
  options.vehicle.wind.y += conditions.wind.y;
  options.vehicle.wind.z += conditions.wind.z;
  options.vehicle.gust_mps = std::max(options.vehicle.gust_mps, conditions.gust_mps);
  if (conditions.max_gust_mps > 0) options.vehicle.max_gust_mps = conditions.max_gust_mps;
  options.sensors.heading_bias_deg += conditions.heading_bias_deg;
  options.sensors.altitude_drift_mps += conditions.altitude_drift_mps;
  if (conditions.frame_rate_hz > 0) options.frame_rate_hz = conditions.frame_rate_hz;
  // The segment tracker's teach clock runs at cruise over the pilot's speed.
  if (options.navigator.repeat.speed.taught_speed_mps == 0) {
    options.navigator.repeat.speed.taught_speed_mps = options.teach_speed_mps;
  }
  options.navigator.repeat.speed.cruise_speed_mps *= conditions.speed_factor;
  return options;
}

}  // namespace

TeachRun SimulateTeach(const SimOptions& options, const std::string& route_path) {
  TeachRun run;
  Flight flight;
  run.status = flight.Init(options);
  if (!run.status.ok()) return run;
  run.route = MeasureRoute(flight.world().route());
  run.landscape = flight.world().landscape();
  ScriptedPilot pilot(flight.world().route(), options.teach_speed_mps);
  flight.vehicle().Reset(pilot.Start());
  run.status = flight.navigator().StartTeach(
      route_path, /*overwrite=*/true,
      {{"source", "retrace simulator"}, {"world_seed", std::to_string(options.world.seed)}});
  if (!run.status.ok()) return run;

  const double dt = flight.dt();
  std::vector<double> render_ms;
  for (double t = 0; t < options.timeout_s; t += dt) {
    const QuadrotorState& s = flight.vehicle().state();
    const VelocityCommand command = pilot.Command(s);
    if (pilot.done()) break;
    const FrameResult frame = flight.Sense(t, {}, &run.status);
    if (!run.status.ok()) return run;
    render_ms.push_back(flight.render_ms());
    // The scripted pilot's frames are all usable: one that is not is a
    // fault worth stopping for, not a frame to skip.
    if (!frame.status.ok()) {
      run.status = frame.status;
      return run;
    }
    run.path.push_back({t, s.position, s.heading_deg, frame.keyframes - 1, "teach"});
    ++run.frames;
    flight.vehicle().Step(command, dt);
  }
  TeachTotals totals;
  run.status = flight.navigator().StopTeach(&totals);
  run.keyframes = totals.keyframes;
  run.render_ms = Median(render_ms);
  return run;
}

RepeatRun SimulateRepeat(const SimOptions& teach_options, const std::string& route_path,
                         const std::vector<Sample>& taught, Scenario scenario) {
  RepeatRun run;
  run.scenario = scenario;
  if (taught.size() < 2) {
    run.status = Status::InvalidArgument("simulator: the taught path is empty");
    return run;
  }
  const ScenarioConditions conditions = ConditionsOf(scenario);
  const SimOptions options = RepeatOptions(teach_options, conditions);
  Flight flight;
  run.status = flight.Init(options);
  if (run.status.ok()) run.status = conditions.camera.Check();
  if (!run.status.ok()) return run;
  flight.SetCameraEffects(conditions.camera);
  flight.vehicle().Reset(RepeatStart(taught, conditions));
  // A kidnapped vehicle does not know its segment: global localization.
  run.status =
      conditions.kidnapped ? flight.navigator().StartRepeat(route_path) : flight.navigator().StartRepeat(route_path, 0);
  if (run.status.ok() && conditions.lighting) run.status = flight.renderer().SetLighting(*conditions.lighting);
  if (!run.status.ok()) return run;
  const int segments = flight.navigator().repeat_route()->segments;

  std::vector<Vec3> taught_path;
  for (const Sample& sample : taught) taught_path.push_back(sample.position);
  TaughtPathCoverage coverage(taught_path, options.completion.corridor_m, StartSample(taught, conditions));
  const double dt = flight.dt();
  const double kick_time = taught.back().time_s * conditions.kick_at_fraction;
  bool kicked = false;
  double disturbed_at = conditions.disturbed_at_start ? 0 : -1;
  double on_path_since = -1;
  double hovering_since = -1;
  std::vector<double> step_ms;
  const auto wall_start = Clock::now();
  double render_s = 0;
  int next_snapshot = 0;
  double t = 0;
  bool finished = false;
  for (; t < options.timeout_s; t += dt) {
    const QuadrotorState& s = flight.vehicle().state();
    if (conditions.kick_at_fraction >= 0 && !kicked && t >= kick_time) {
      flight.vehicle().Kick(conditions.kick_deg);
      kicked = true;
      disturbed_at = t;
      on_path_since = -1;
    }
    const FrameResult step = flight.Sense(
        t, conditions.occluders ? OccludersAt(flight.world(), taught, t) : std::vector<Box>{}, &run.status);
    if (!run.status.ok()) return run;
    render_s += flight.render_ms() / 1000;
    if (!step.status.ok() && run.unusable_frames++ == 0) run.first_unusable_reason = step.status.message();
    run.image_cue_frames += std::string_view(step.heading_source) == "image-cue" ? 1 : 0;
    step_ms.push_back(step.milliseconds);
    ++run.frames;
    std::size_t nearest = 0;
    const double cross = DistanceToPath(taught_path, s.position.x, s.position.y, &nearest);
    run.cross_track_m.push_back(cross);
    coverage.Pass(s.position);
    const double taught_psi = taught[nearest].heading_deg * M_PI / 180;
    run.signed_offset_m.push_back((s.position.x - taught[nearest].position.x) * std::cos(taught_psi) -
                                  (s.position.y - taught[nearest].position.y) * std::sin(taught_psi));
    const Sample& pose = taught[NearestTaughtPose(taught, s.position, s.heading_deg)];
    run.altitude_error_m.push_back(s.position.z - pose.position.z);
    run.yaw_error_deg.push_back(AngleDifferenceDegrees(s.heading_deg, pose.heading_deg));
    if (next_snapshot < options.snapshots && step.state == RepeatState::kTracking &&
        step.segment >= (next_snapshot * segments) / options.snapshots) {
      run.snapshots.push_back({t, step.segment, step.frame.clone(), step.matched_points, step.keyframe_points});
      ++next_snapshot;
    }
    run.path.push_back({t, s.position, s.heading_deg, step.segment, RepeatStateName(step.state)});
    // Designated, so that a field added to StepTrace cannot shift the rest.
    run.steps.push_back({.end_matches = step.end_matches,
                         .steering_matches = static_cast<int>(step.matched_points.size()),
                         .size_ratio = step.size_ratio,
                         .expansion = step.expansion,
                         .desired_heading_deg = step.desired_heading_deg,
                         .desired_height_m = step.desired_height_m,
                         .forward_speed_mps = step.forward_speed_mps,
                         .hovering_climb = step.hovering_climb,
                         .odometer_fix_keyframe = step.odometer_fix_keyframe,
                         .odometer_flown_s = step.odometer_flown_s,
                         .odometer_taught_to_end_s = step.odometer_taught_to_end_s,
                         .heading_source = step.heading_source,
                         .heading_cue_deg = step.heading_cue_deg,
                         .heading_cue_read = step.heading_cue_keyframe >= 0,
                         .heading_cue_confident = step.heading_cue_confident,
                         .lateral_offset_m = step.lateral_offset_m,
                         .lateral_offset_ratio = step.lateral_offset_ratio,
                         .lateral_speed_mps = step.lateral_speed_mps,
                         .lateral_refusal = step.lateral_refusal,
                         .heading_bias_deg = step.heading_bias_deg,
                         .height_bias_m = step.height_bias_m,
                         .ground_velocity = step.ground_velocity,
                         .exposure_gain = step.exposure_gain,
                         .equalized = step.equalized,
                         .lost_for_s = step.lost_for_s,
                         .hovering_lost = step.hovering_lost});
    // Recovered: tracking, within 1 m and 10 degrees of the taught path,
    // and still so a second later (a yaw kick leaves the position on the
    // path, so position alone would call it recovered at once).
    const bool on_path = cross < 1.0 && std::abs(run.yaw_error_deg.back()) < 10 && step.state == RepeatState::kTracking;
    if (disturbed_at >= 0 && t >= disturbed_at && run.recovery_s == 0) {
      if (!on_path) {
        on_path_since = -1;
      } else if (on_path_since < 0) {
        on_path_since = t;
      } else if (t - on_path_since >= 1.0) {
        run.recovery_s = std::max(on_path_since - disturbed_at, dt);
      }
    }
    if (cross > 1.0) run.time_outside_1m_s += dt;
    if (step.state == RepeatState::kFinished) {
      finished = true;
      break;
    }
    if (cross > options.completion.abandon_beyond_m) {
      run.abandoned = true;
      break;
    }
    run.hovering_lost_frames += step.hovering_lost ? 1 : 0;
    if (!step.hovering_lost) {
      hovering_since = -1;
    } else if (hovering_since < 0) {
      hovering_since = t;
    }
    if (hovering_since >= 0 && t - hovering_since >= options.completion.give_up_hovering_s) {
      run.gave_up = true;
      break;
    }
    flight.vehicle().Step(step.command, dt);
  }
  run.time_s = t;
  const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
  run.control_rate_hz = wall > 0 ? run.frames / wall : 0;
  run.step_ms = Median(step_ms);
  run.render_fps = render_s > 0 ? run.frames / render_s : 0;
  if (!run.cross_track_m.empty()) {
    std::vector<double> sorted = run.cross_track_m;
    std::sort(sorted.begin(), sorted.end());
    double sum = 0, a2 = 0, yaw = 0, yaw2 = 0;
    for (double c : sorted) sum += c;
    for (double a : run.altitude_error_m) a2 += a * a;
    for (double y : run.yaw_error_deg) {
      yaw += std::abs(y);
      yaw2 += y * y;
    }
    const double n = static_cast<double>(sorted.size());
    run.cross_track_mean_m = sum / n;
    run.cross_track_p95_m = sorted[static_cast<std::size_t>(0.95 * (n - 1))];
    run.cross_track_max_m = sorted.back();
    run.altitude_rms_m = std::sqrt(a2 / n);
    run.yaw_error_mean_deg = yaw / n;
    run.yaw_rms_deg = std::sqrt(yaw2 / n);
  }
  run.verdict = JudgeFlight(options.completion, {.finished = finished,
                                                 .stopped_at = flight.vehicle().state().position,
                                                 .taught_end = taught.back().position,
                                                 .max_cross_track_m = run.cross_track_max_m,
                                                 .skipped = coverage.Skipped()});
  if (run.abandoned) {
    run.verdict.why = "abandoned " + std::to_string(static_cast<int>(options.completion.abandon_beyond_m)) +
                      " m off the taught path at " + std::to_string(static_cast<int>(t)) + " s";
  }
  if (run.gave_up) {
    run.verdict.why = "gave up at " + std::to_string(static_cast<int>(t)) + " s, after hovering lost for " +
                      std::to_string(static_cast<int>(options.completion.give_up_hovering_s)) + " s";
  }
  run.completed = run.verdict.completed;
  return run;
}

}  // namespace retrace::sim

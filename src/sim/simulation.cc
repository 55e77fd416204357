#include "retrace/sim/simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace retrace::sim {
namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double Bearing(const Vec3& from, const Vec3& to) {
  return WrapDegrees360(std::atan2(to.x - from.x, to.y - from.y) * 180 / M_PI);
}

}  // namespace

Status SimOptions::Check() const {
  Status status = world.Check();
  if (status.ok()) status = camera.Check();
  if (status.ok()) status = vehicle.Check();
  if (status.ok()) status = teach.Check();
  if (status.ok()) status = repeat.Check();
  if (!status.ok()) return status.WithContext("simulator");
  if (!(frame_rate_hz >= 1 && frame_rate_hz <= 200)) return Status::InvalidArgument("simulator: frame_rate_hz in [1, 200]");
  if (!(teach_speed_mps > 0) || !(timeout_s > 0)) return Status::InvalidArgument("simulator: speeds and timeout must be > 0");
  return Status::Ok();
}

const char* ScenarioName(Scenario scenario) {
  switch (scenario) {
    case Scenario::kNominal: return "nominal";
    case Scenario::kStartOffset: return "start-offset";
    case Scenario::kKidnapped: return "kidnapped";
    case Scenario::kCollision: return "collision";
  }
  return "unknown";
}

TeachRun SimulateTeach(const SimOptions& options, const std::string& route_path) {
  TeachRun run;
  run.status = options.Check();
  if (!run.status.ok()) return run;
  const World world(options.world);
  Renderer renderer;
  run.status = renderer.Init(world, options.camera);
  if (!run.status.ok()) return run;
  Quadrotor vehicle(&world, options.vehicle);
  Sensors sensors(options.sensors);
  const std::vector<Vec3>& waypoints = world.route();
  QuadrotorState start;
  start.position = waypoints[0];
  start.heading_deg = Bearing(waypoints[0], waypoints[1]);
  vehicle.Reset(start);
  TeachRecorder teach;
  RouteInfo info;
  info.metadata = {{"source", "retrace simulator"}, {"world_seed", std::to_string(options.world.seed)}};
  run.status = teach.Start(route_path, options.teach, info, /*overwrite=*/true);
  if (!run.status.ok()) return run;

  const double dt = 1.0 / options.frame_rate_hz;
  std::size_t target = 1;
  std::vector<double> render_ms;
  cv::Mat grey;
  for (double t = 0; t < options.timeout_s && target < waypoints.size(); t += dt) {
    const QuadrotorState& s = vehicle.state();
    const auto render_start = Clock::now();
    run.status = renderer.Render({s.position, s.heading_deg}, &grey);
    if (!run.status.ok()) return run;
    render_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - render_start).count());
    double heading = 0, altitude = 0;
    sensors.Read(s, dt, &heading, &altitude);
    const TeachStep step = teach.Offer(grey, {t, heading, altitude});
    if (!step.status.ok()) {
      run.status = step.status;
      return run;
    }
    run.path.push_back({t, s.position, s.heading_deg, teach.keyframes() - 1, "teach"});
    ++run.frames;
    // The pilot: head for the next waypoint, slow down in turns, hold its altitude.
    const Vec3& w = waypoints[target];
    if (std::hypot(w.x - s.position.x, w.y - s.position.y) < 1.5) {
      ++target;
      continue;
    }
    const double error = AngleDifferenceDegrees(Bearing(s.position, w), s.heading_deg);
    VelocityCommand command;
    command.yaw_rate_dps = std::clamp(1.5 * error, -30.0, 30.0);
    command.forward_mps = options.teach_speed_mps * std::max(0.2, std::cos(error * M_PI / 180));
    command.vertical_mps = std::clamp(w.z - s.position.z, -0.5, 0.5);
    vehicle.Step(command, dt);
  }
  run.status = teach.Finish();
  run.keyframes = teach.keyframes();
  run.render_ms = Median(render_ms);
  return run;
}

RepeatRun SimulateRepeat(const SimOptions& options, const std::string& route_path,
                         const std::vector<Sample>& taught, Scenario scenario) {
  RepeatRun run;
  run.scenario = scenario;
  run.status = options.Check();
  if (!run.status.ok()) return run;
  if (taught.size() < 2) {
    run.status = Status::InvalidArgument("simulator: the taught path is empty");
    return run;
  }
  const World world(options.world);
  Renderer renderer;
  run.status = renderer.Init(world, options.camera);
  if (!run.status.ok()) return run;
  LoadedRoute route;
  run.status = LoadRoute(route_path, &route);
  if (!run.status.ok()) return run;
  RepeatEngine engine;
  run.status = engine.Load(std::move(route), options.repeat);
  if (!run.status.ok()) return run;

  Quadrotor vehicle(&world, options.vehicle);
  Sensors sensors(options.sensors);
  QuadrotorState start;
  start.position = taught.front().position;
  start.heading_deg = taught.front().heading_deg;
  if (scenario == Scenario::kStartOffset) {
    const double psi = start.heading_deg * M_PI / 180;
    start.position.x += std::cos(psi);  // 1 m to the right
    start.position.y -= std::sin(psi);
    start.position.z += 0.5;
    start.heading_deg = WrapDegrees360(start.heading_deg + 20);
  } else if (scenario == Scenario::kKidnapped) {
    const Sample& middle = taught[taught.size() / 2];
    start.position = middle.position;
    start.heading_deg = middle.heading_deg;
  }
  vehicle.Reset(start);
  run.status = scenario == Scenario::kKidnapped ? engine.Start() : engine.Start(0);
  if (!run.status.ok()) return run;

  std::vector<Vec3> taught_path;
  for (const Sample& sample : taught) taught_path.push_back(sample.position);
  const double dt = 1.0 / options.frame_rate_hz;
  const double kick_time = taught.back().time_s * 0.4;
  bool kicked = false;
  double disturbed_at = scenario == Scenario::kNominal ? -1 : 0;
  std::vector<double> step_ms, altitude_errors2, yaw_errors;
  cv::Mat grey;
  const auto wall_start = Clock::now();
  double t = 0;
  for (; t < options.timeout_s; t += dt) {
    const QuadrotorState& s = vehicle.state();
    if (scenario == Scenario::kCollision && !kicked && t >= kick_time) {
      vehicle.Kick(90);
      kicked = true;
      disturbed_at = t;
    }
    run.status = renderer.Render({s.position, s.heading_deg}, &grey);
    if (!run.status.ok()) return run;
    double heading = 0, altitude = 0;
    sensors.Read(s, dt, &heading, &altitude);
    const RepeatStep step = engine.Step(grey, {t, heading, altitude});
    if (!step.status.ok()) {
      run.status = step.status;
      return run;
    }
    step_ms.push_back(step.total_milliseconds);
    ++run.frames;
    std::size_t nearest = 0;
    const double cross = DistanceToPath(taught_path, s.position.x, s.position.y, &nearest);
    run.cross_track_m.push_back(cross);
    altitude_errors2.push_back(std::pow(s.position.z - taught[nearest].position.z, 2));
    yaw_errors.push_back(std::abs(AngleDifferenceDegrees(s.heading_deg, taught[nearest].heading_deg)));
    run.path.push_back({t, s.position, s.heading_deg, step.segment, RepeatStateName(step.state)});
    if (disturbed_at >= 0 && run.recovery_s == 0 && t > disturbed_at + 1 && cross < 1.0 &&
        step.state == RepeatState::kTracking) {
      run.recovery_s = t - disturbed_at;
    }
    if (step.state == RepeatState::kFinished) {
      run.completed = true;
      break;
    }
    VelocityCommand command;
    command.forward_mps = step.forward_speed_mps;
    command.yaw_rate_dps = options.yaw_gain_per_s * AngleDifferenceDegrees(step.desired_heading_deg, heading);
    command.vertical_mps = options.climb_gain_per_s * (step.desired_height_m - altitude);
    vehicle.Step(command, dt);
  }
  run.time_s = t;
  const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
  run.control_rate_hz = wall > 0 ? run.frames / wall : 0;
  run.step_ms = Median(step_ms);
  if (!run.cross_track_m.empty()) {
    std::vector<double> sorted = run.cross_track_m;
    std::sort(sorted.begin(), sorted.end());
    double sum = 0, a2 = 0, yaw = 0;
    for (double c : sorted) sum += c;
    for (double a : altitude_errors2) a2 += a;
    for (double y : yaw_errors) yaw += y;
    const double n = static_cast<double>(sorted.size());
    run.cross_track_mean_m = sum / n;
    run.cross_track_p95_m = sorted[static_cast<std::size_t>(0.95 * (n - 1))];
    run.cross_track_max_m = sorted.back();
    run.altitude_rms_m = std::sqrt(a2 / n);
    run.yaw_error_mean_deg = yaw / n;
  }
  return run;
}

}  // namespace retrace::sim

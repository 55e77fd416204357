#include "retrace/sim_vehicle/live_vehicle.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <thread>

#include "retrace/core/angles.h"
#include "retrace/core/telemetry.h"
#include "retrace/mavlink/messages.h"
#include "retrace/mavlink/transport.h"
#include "retrace/sim/renderer.h"
#include "retrace/sim/vehicle.h"
#include "retrace/sim/world.h"

namespace retrace::sim_vehicle {
namespace {

using Clock = std::chrono::steady_clock;

// How long retrace's link may take to notice each fault before it must
// hover (or fall silent): its camera timeout (0.5 s) plus a frame; its link
// timeout (1 s) after the last heartbeat, which came up to a heartbeat
// period before the cut; the next heartbeat (1 Hz) showing the new mode.
constexpr double kVideoGraceS = 0.8, kLinkGraceS = 2.2, kModeGraceS = 1.3;

bool Within(double t, double at, double length) { return at >= 0 && t >= at && t < at + length; }

// The set-points the companion sent while one fault lasted.
class FaultWatch {
 public:
  FaultWatch(std::string kind, double at_s, double for_s, double grace_s) {
    report_ = {std::move(kind), at_s, for_s, grace_s, 0, 0, 0};
  }
  bool scheduled() const { return report_.at_s >= 0; }
  void OnSetpoint(double t, const VelocityCommand& c) {
    if (!Within(t, report_.at_s + report_.grace_s, report_.for_s - report_.grace_s)) return;
    ++report_.setpoints;
    report_.max_setpoint_mps =
        std::max(report_.max_setpoint_mps, std::hypot(std::hypot(c.forward_mps, c.lateral_mps), c.vertical_mps));
    report_.max_setpoint_dps = std::max(report_.max_setpoint_dps, std::abs(c.yaw_rate_dps));
  }
  const FaultReport& report() const { return report_; }

 private:
  FaultReport report_;
};

// The ground below the route's start is home; the vehicle starts there,
// disarmed, or armed and hovering at the start.
sim::Vec3 StartPosition(const LiveVehicleOptions& options, const std::vector<sim::Sample>& taught,
                        const sim::World& world) {
  sim::Vec3 start = taught.front().position;
  if (options.start_on_ground) start.z = world.TerrainHeight(start.x, start.y);
  return start;
}

AutopilotModelOptions ModelOptions(const LiveVehicleOptions& options, const std::vector<sim::Sample>& taught,
                                   const sim::World& world) {
  AutopilotModelOptions autopilot = options.autopilot;
  autopilot.start_armed = !options.start_on_ground;
  autopilot.home_amsl_m = world.TerrainHeight(taught.front().position.x, taught.front().position.y);
  return autopilot;
}

class LiveVehicle {
 public:
  LiveVehicle(const LiveVehicleOptions& options, const std::vector<sim::Sample>& taught)
      : options_(options), taught_(taught), parser_(mavlink::FindMessage) {}
  Status Init();
  LiveVehicleRun Run(const std::atomic<bool>* stop);

 private:
  double Now() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  double SinceOffboard(double t) const { return offboard_at_ < 0 ? -1 : t - offboard_at_; }
  void ReceiveUntil(Clock::time_point deadline);
  Status Tick(double t, double dt);
  void ApplyFaults(double t);
  bool Over(double t) const;
  void Finish(LiveVehicleRun* run) const;

  LiveVehicleOptions options_;
  const std::vector<sim::Sample>& taught_;
  std::vector<sim::Vec3> taught_path_;
  std::optional<sim::TaughtPathCoverage> coverage_;  // made in Init(), once the taught path is known
  std::unique_ptr<sim::World> world_;
  sim::Renderer renderer_;
  std::unique_ptr<sim::Quadrotor> vehicle_;
  sim::Sensors sensors_;
  GroundVelocityLoop autopilot_velocity_;  // LiveVehicleOptions::autopilot_holds_ground
  RtpVideoSender video_;
  std::unique_ptr<mavlink::Transport> transport_;
  std::optional<AutopilotModel> model_;  // made in Init(): its home is the world's ground
  mavlink::Parser parser_;
  std::vector<FaultWatch> watches_;
  Clock::time_point start_;
  cv::Mat frame_;
  double offboard_at_ = -1, left_offboard_at_ = -1;
  bool pilot_switched_ = false;
  LiveVehicleRun run_;
  double cross_sum_ = 0;
  int cross_count_ = 0;
};

Status LiveVehicle::Init() {
  Status status = options_.Check();
  if (!status.ok()) return status;
  if (taught_.size() < 2) return Status::InvalidArgument("simulated vehicle: the taught path is empty");
  for (const sim::Sample& sample : taught_) taught_path_.push_back(sample.position);
  coverage_.emplace(taught_path_, options_.sim.completion.corridor_m);
  world_ = std::make_unique<sim::World>(options_.sim.world);
  status = renderer_.Init(*world_, options_.sim.camera);
  if (!status.ok()) return status;
  vehicle_ = std::make_unique<sim::Quadrotor>(world_.get(), options_.sim.vehicle);
  model_.emplace(ModelOptions(options_, taught_, *world_));
  sim::QuadrotorState start;
  start.position = StartPosition(options_, taught_, *world_);
  start.heading_deg = taught_.front().heading_deg;
  vehicle_->Reset(start);
  sensors_ = sim::Sensors(options_.sim.sensors);
  autopilot_velocity_ = GroundVelocityLoop(options_.autopilot_velocity);
  RtpVideoOptions video = options_.video;
  video.width = options_.sim.camera.width;
  video.height = options_.sim.camera.height;
  video.frame_rate_hz = options_.sim.frame_rate_hz;
  status = video_.Open(video);
  if (status.ok() && !options_.sdp_path.empty()) status = video_.WriteSdp(options_.sdp_path);
  if (status.ok()) status = mavlink::OpenTransport(options_.mavlink_url, &transport_);
  if (!status.ok()) return status;
  const FaultScript& f = options_.faults;
  watches_.emplace_back("video cut", f.video_cut_at_s, f.video_cut_for_s, kVideoGraceS);
  watches_.emplace_back("link cut", f.link_cut_at_s, f.link_cut_for_s, kLinkGraceS);
  watches_.emplace_back("pilot mode switch", f.pilot_mode_switch_at_s, 1e9, kModeGraceS);
  return Status::Ok();
}

void LiveVehicle::ReceiveUntil(Clock::time_point deadline) {
  std::vector<std::uint8_t> bytes;
  std::vector<mavlink::Frame> frames;
  for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
    bytes.clear();
    const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
    (void)transport_->Receive(&bytes, std::max(wait, std::chrono::milliseconds(1)));
    frames.clear();
    parser_.Feed(bytes.data(), bytes.size(), &frames);
    const double t = Now();
    for (const mavlink::Frame& frame : frames) {
      const int before = model_->setpoints();
      model_->OnFrame(frame, t);
      if (model_->setpoints() == before) continue;
      for (FaultWatch& watch : watches_) watch.OnSetpoint(SinceOffboard(t), model_->last_setpoint());
    }
  }
}

void LiveVehicle::ApplyFaults(double t) {
  const double since = SinceOffboard(t);
  if (!pilot_switched_ && options_.faults.pilot_mode_switch_at_s >= 0 &&
      since >= options_.faults.pilot_mode_switch_at_s) {
    pilot_switched_ = true;
    model_->PilotSetsMode(AutopilotMode::kPilot, t);
  }
}

Status LiveVehicle::Tick(double t, double dt) {
  if (model_->companion_flying() && offboard_at_ < 0) offboard_at_ = t;
  if (offboard_at_ >= 0 && !model_->companion_flying() && left_offboard_at_ < 0) left_offboard_at_ = t;
  ApplyFaults(t);
  const double since = SinceOffboard(t);
  const FaultScript& f = options_.faults;
  const sim::QuadrotorState& s = vehicle_->state();
  Telemetry sensed{t};
  sensors_.Read(s, dt, &sensed.heading_deg, &sensed.altitude_m);
  sensors_.ReadGroundVelocity(s, &sensed.forward_speed_mps, &sensed.lateral_speed_mps);
  // The range finder reads the simulator's altimeter, as the in-process
  // flights' navigator does, so both fly to the same heights (the valley
  // floor's undulation of +-0.3 m is not in it; docs/simulator.md). The
  // velocity is turned into north and east by the compass, as the
  // autopilot's estimator does, so the companion turning it back by
  // ATTITUDE's yaw gets the flow's own body-frame reading.
  AutopilotReadings readings{sensed.heading_deg, s.yaw_rate_dps, sensed.altitude_m, sensed.altitude_m};
  BodyToEastNorth(sensed.heading_deg, sensed.forward_speed_mps, sensed.lateral_speed_mps, &readings.ground_east_mps,
                  &readings.ground_north_mps);
  std::vector<std::uint8_t> out;
  model_->Tick(t, readings, &out);
  if (!Within(since, f.link_cut_at_s, f.link_cut_for_s)) {
    (void)transport_->Send(out.data(), out.size());  // a udpin link fails until the companion speaks
  }
  Status status = renderer_.Render({s.position, s.heading_deg}, &frame_);
  if (!status.ok()) return status;
  if (!Within(since, f.video_cut_at_s, f.video_cut_for_s)) {
    status = video_.Send(frame_);
    if (!status.ok()) return status;
  }
  ++run_.frames;
  run_.path.push_back({t, s.position, s.heading_deg, -1, model_->mode_name()});
  if (offboard_at_ >= 0) {
    const double cross = sim::DistanceToPath(taught_path_, s.position.x, s.position.y, nullptr);
    run_.cross_track_max_m = std::max(run_.cross_track_max_m, cross);
    coverage_->Pass(s.position);
    cross_sum_ += cross;
    ++cross_count_;
  }
  VelocityCommand command = model_->Command();
  if (options_.autopilot_holds_ground) (void)autopilot_velocity_.Correct(sensed, &command);
  vehicle_->Step(command, dt);
  return Status::Ok();
}

bool LiveVehicle::Over(double t) const {
  if (t >= options_.max_seconds) return true;
  if (offboard_at_ < 0) return t >= options_.wait_for_offboard_s;
  return left_offboard_at_ >= 0 && t - left_offboard_at_ >= options_.end_after_offboard_s;
}

void LiveVehicle::Finish(LiveVehicleRun* run) const {
  run->offboard_s = model_->offboard_s();
  run->setpoints = model_->setpoints();
  run->setpoints_refused = model_->setpoints_refused();
  run->takeoffs_abandoned = model_->takeoffs_abandoned();
  run->events = model_->events();
  run->cross_track_mean_m = cross_count_ > 0 ? cross_sum_ / cross_count_ : 0;
  for (const FaultWatch& watch : watches_) {
    if (watch.scheduled()) run->faults.push_back(watch.report());
  }
  const bool let_go = offboard_at_ >= 0 && left_offboard_at_ >= 0;
  run->verdict = sim::JudgeFlight(options_.sim.completion, {.finished = let_go,
                                                            .stopped_at = vehicle_->state().position,
                                                            .taught_end = taught_.back().position,
                                                            .max_cross_track_m = run->cross_track_max_m,
                                                            .skipped = coverage_->Skipped()});
  // JudgeFlight speaks of the engine's claim; the vehicle knows only when
  // OFFBOARD ended, and why (the last mode change).
  char why[200] = "";
  if (offboard_at_ < 0) {
    std::snprintf(why, sizeof why, "never flown: the companion did not take OFFBOARD");
  } else if (!let_go) {
    std::snprintf(why, sizeof why, "still in OFFBOARD when the vehicle ended, %.2f m from the taught end",
                  run->verdict.end_error_m);
  } else if (run->verdict.false_finish) {
    std::snprintf(why, sizeof why, "OFFBOARD ended %.2f m (%+.2f m in height) from the taught end",
                  run->verdict.end_error_m, run->verdict.end_height_error_m);
  }
  if (*why) run->verdict.why = why;
}

LiveVehicleRun LiveVehicle::Run(const std::atomic<bool>* stop) {
  const double dt = 1.0 / options_.sim.frame_rate_hz;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(dt));
  start_ = Clock::now();
  auto due = start_;
  double t = 0;
  while (!(stop && *stop) && !Over(t)) {
    run_.status = Tick(t, dt);
    if (!run_.status.ok()) break;
    due += period;
    // Behind by more than a frame (a slow render): the world does not
    // wait, so neither does the schedule; the overrun is counted.
    if (Clock::now() > due + period) {
      ++run_.overruns;
      due = Clock::now();
    }
    ReceiveUntil(due);
    t = Now();
  }
  run_.time_s = t;
  Finish(&run_);
  return std::move(run_);
}

}  // namespace

Status FaultScript::Check() const {
  for (double v : {video_cut_for_s, link_cut_for_s}) {
    if (!(v >= 0 && v < 3600)) return Status::InvalidArgument("simulated vehicle: a fault lasts 0 to 3600 s");
  }
  for (double v : {video_cut_at_s, link_cut_at_s, pilot_mode_switch_at_s}) {
    if (!std::isfinite(v) || v > 3600)
      return Status::InvalidArgument("simulated vehicle: fault times must be finite, at most 3600 s");
  }
  return Status::Ok();
}

Status LiveVehicleOptions::Check() const {
  Status status = sim.Check();
  if (status.ok()) status = autopilot.Check();
  if (status.ok()) status = faults.Check();
  if (status.ok() && autopilot_holds_ground) status = autopilot_velocity.Check();
  if (!status.ok()) return status;
  if (mavlink_url.empty()) return Status::InvalidArgument("simulated vehicle: no MAVLink URL");
  for (double v : {end_after_offboard_s, wait_for_offboard_s, max_seconds}) {
    if (!(v > 0 && v <= 86400)) return Status::InvalidArgument("simulated vehicle: durations must be in (0, 86400] s");
  }
  return Status::Ok();
}

LiveVehicleRun RunLiveVehicle(const LiveVehicleOptions& options, const std::vector<sim::Sample>& taught,
                              const std::atomic<bool>* stop) {
  LiveVehicle vehicle(options, taught);
  const Status status = vehicle.Init();
  if (!status.ok()) {
    LiveVehicleRun run;
    run.status = status;
    return run;
  }
  return vehicle.Run(stop);
}

}  // namespace retrace::sim_vehicle

#include "apps/retrace/sim_vehicle_command.h"

#include <filesystem>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/sim_report.h"
#include "retrace/mavlink/transport.h"
#include "retrace/sim_vehicle/live_vehicle.h"

namespace retrace::cli {
namespace {

Status ParseVideo(const std::string& text, sim_vehicle::RtpVideoOptions* video) {
  const auto colon = text.rfind(':');
  const std::string port = colon == std::string::npos ? "" : text.substr(colon + 1);
  if (colon == std::string::npos || colon == 0 || port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos) {
    return Status::InvalidArgument("--video: '" + text + "' is not HOST:PORT (e.g. 127.0.0.1:5600)");
  }
  video->host = text.substr(0, colon);
  video->port = std::stoi(port);
  return video->Check();
}

Status Fault(const std::vector<double>& at_for, const char* name, double* at, double* length) {
  if (at_for.empty()) return Status::Ok();
  if (at_for.size() != 2 || at_for[0] < 0 || at_for[1] <= 0) {
    return Status::InvalidArgument(std::string("--") + name + ": give AT,FOR in seconds (AT >= 0, FOR > 0)");
  }
  *at = at_for[0];
  *length = at_for[1];
  return Status::Ok();
}

Status VehicleOptions(const SimVehicleArgs& args, const sim::SimOptions& sim, const std::string& out,
                      sim_vehicle::LiveVehicleOptions* options) {
  options->sim = sim;
  options->sim.frame_rate_hz = args.frame_rate_hz;
  options->mavlink_url = args.mavlink;
  options->sdp_path = args.sdp.empty() ? (std::filesystem::path(out) / "camera.sdp").string() : args.sdp;
  options->max_seconds = args.max_seconds;
  options->wait_for_offboard_s = args.wait_for_offboard_s;
  options->faults.pilot_mode_switch_at_s = args.pilot_switch_at_s;
  options->start_on_ground = args.on_ground;
  if (args.wind.size() == 2) {
    options->sim.vehicle.wind.x += args.wind[0];
    options->sim.vehicle.wind.y += args.wind[1];
  }
  if (!sim_vehicle::ParseFirmware(args.autopilot, &options->autopilot.firmware)) {
    return Status::InvalidArgument("--autopilot must be px4 or ardupilot, got " + args.autopilot);
  }
  mavlink::TransportSpec spec;
  Status status = mavlink::ParseTransportUrl(args.mavlink, &spec);
  if (status.ok()) status = ParseVideo(args.video, &options->video);
  if (status.ok())
    status = Fault(args.video_cut, "cut-video", &options->faults.video_cut_at_s, &options->faults.video_cut_for_s);
  if (status.ok())
    status = Fault(args.link_cut, "cut-link", &options->faults.link_cut_at_s, &options->faults.link_cut_for_s);
  return status.ok() ? options->Check() : status;
}

nlohmann::json RunJson(const sim_vehicle::LiveVehicleRun& run, sim_vehicle::Firmware firmware) {
  nlohmann::json faults = nlohmann::json::array(), events = nlohmann::json::array();
  for (const auto& f : run.faults) {
    faults.push_back({{"kind", f.kind},
                      {"at_s", f.at_s},
                      {"for_s", f.for_s},
                      {"grace_s", f.grace_s},
                      {"setpoints", f.setpoints},
                      {"max_setpoint_mps", f.max_setpoint_mps},
                      {"max_setpoint_dps", f.max_setpoint_dps}});
  }
  for (const auto& e : run.events) events.push_back({{"time_s", e.time_s}, {"text", e.text}});
  return {{"autopilot", sim_vehicle::FirmwareName(firmware)},
          {"completed", run.verdict.completed},
          {"why", run.verdict.why},
          {"end_error_m", run.verdict.end_error_m},
          {"end_height_error_m", run.verdict.end_height_error_m},
          {"cross_track_mean_m", run.cross_track_mean_m},
          {"cross_track_max_m", run.cross_track_max_m},
          {"time_s", run.time_s},
          {"offboard_s", run.offboard_s},
          {"frames", run.frames},
          {"setpoints", run.setpoints},
          {"setpoints_refused", run.setpoints_refused},
          {"takeoffs_abandoned", run.takeoffs_abandoned},
          {"overruns", run.overruns},
          {"faults", faults},
          {"events", events}};
}

}  // namespace

void AddSimVehicleOptions(CLI::App* command, SimVehicleArgs* args) {
  command
      ->add_option("--mavlink", args->mavlink,
                   "The companion's link: udpout://127.0.0.1:14540 (as PX4 SITL), udpin://:PORT or serial:DEV:BAUD")
      ->required();
  command->add_option("--video", args->video, "Where the H.264/RTP camera stream goes (HOST:PORT)")
      ->capture_default_str();
  command->add_option("--sdp", args->sdp, "The stream's SDP file, for retrace fly --camera (default OUT/camera.sdp)");
  command->add_option("--rate", args->frame_rate_hz, "Camera and physics rate (Hz)")
      ->check(FiniteIn(5, 60))
      ->capture_default_str();
  command->add_option("--max-seconds", args->max_seconds, "End the vehicle after this long")
      ->check(FiniteIn(1, 86400))
      ->capture_default_str();
  command->add_option("--wait-for-offboard", args->wait_for_offboard_s, "End if nobody takes OFFBOARD within this")
      ->check(FiniteIn(1, 86400))
      ->capture_default_str();
  command->add_option("--cut-video", args->video_cut, "Fault: no video from AT for FOR seconds (into OFFBOARD)")
      ->delimiter(',')
      ->expected(2);
  command->add_option("--cut-link", args->link_cut, "Fault: no MAVLink from the vehicle from AT for FOR seconds")
      ->delimiter(',')
      ->expected(2);
  command
      ->add_option("--pilot-switch", args->pilot_switch_at_s,
                   "Fault: the pilot flips to POSCTL (ArduCopter: LOITER) AT seconds in")
      ->check(FiniteIn(0, 86400));
  command
      ->add_option("--autopilot", args->autopilot,
                   "The firmware it behaves as: px4 (OFFBOARD, Hold failsafe) or ardupilot (ArduCopter: GUIDED)")
      ->check(CLI::IsMember({"px4", "ardupilot"}))
      ->capture_default_str();
  command->add_flag("--on-ground", args->on_ground,
                    "Start disarmed on the ground below the route's start (for fly --takeoff), not hovering at it");
  command->add_option("--wind", args->wind, "A steady wind, EAST,NORTH in m/s (e.g. 0.7,0.7: the wind scenario's)")
      ->delimiter(',')
      ->expected(2)
      ->check(FiniteIn(-10, 10));
}

int RunSimVehicle(const SimVehicleArgs& args, const sim::SimOptions& options, const std::string& out,
                  const std::string& route, const std::vector<sim::Sample>& taught, bool json) {
  sim_vehicle::LiveVehicleOptions vehicle;
  Status status = VehicleOptions(args, options, out, &vehicle);
  if (!status.ok()) return Fail(status);
  std::cerr << fmt::format(
      "sim vehicle: a {} quadrotor {} on {}; camera H.264/RTP to {}:{}, SDP {}\nfly it: retrace fly --route {} "
      "--camera {} --mavlink udpin://:PORT --set-mode{}\n",
      vehicle.autopilot.firmware == sim_vehicle::Firmware::kPx4 ? "PX4-like" : "ArduCopter-like",
      args.on_ground
          ? "on the ground below the route's start (disarmed)"
          : fmt::format("at the route's start (armed, {})",
                        sim_vehicle::AutopilotModeName(vehicle.autopilot.firmware, sim_vehicle::AutopilotMode::kPilot)),
      vehicle.mavlink_url, vehicle.video.host, vehicle.video.port, vehicle.sdp_path, route, vehicle.sdp_path,
      args.on_ground ? " --takeoff 2" : "");
  sim_vehicle::LiveVehicleRun run;
  {
    StopOnSignal stop_on_signal;
    run = sim_vehicle::RunLiveVehicle(vehicle, taught, stop_on_signal.flag());
  }
  if (!run.status.ok()) return Fail(run.status);
  status = WriteTruth((std::filesystem::path(out) / "vehicle_truth.csv").string(), run.path);
  if (!status.ok()) return Fail(status);
  for (const auto& e : run.events) std::cerr << fmt::format("sim vehicle {:6.1f} s: {}\n", e.time_s, e.text);
  if (json) {
    std::cout << RunJson(run, vehicle.autopilot.firmware).dump() << "\n";
  } else {
    std::cout << fmt::format(
        "sim vehicle: {} after {:.1f} s ({:.1f} s in {}); end error {:.2f} m ({:+.2f} m in height); "
        "cross-track mean {:.2f} m, max {:.2f} m; {} frames, {} set-points, {} overruns\n",
        run.verdict.completed ? "completed" : "NOT completed (" + run.verdict.why + ")", run.time_s, run.offboard_s,
        sim_vehicle::AutopilotModeName(vehicle.autopilot.firmware, sim_vehicle::AutopilotMode::kCompanion),
        run.verdict.end_error_m, run.verdict.end_height_error_m, run.cross_track_mean_m, run.cross_track_max_m,
        run.frames, run.setpoints, run.overruns);
  }
  return run.verdict.completed ? kExitOk : kExitFailure;
}

}  // namespace retrace::cli

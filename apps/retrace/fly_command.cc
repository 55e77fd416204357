// `retrace fly`: repeats a route on board, from a live camera, commanding a
// PX4 or ArduPilot autopilot over MAVLink (issue 19). The loop is the
// library's Flight (fly/flight.h); this file parses, prints and writes.
#include <filesystem>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/fly_command.h"
#include "apps/retrace/repeat_csv.h"
#include "retrace/core/process_memory.h"
#include "retrace/fly/flight.h"
#include "retrace/navigator/navigator_options.h"

namespace retrace::cli {
namespace {

std::string VehicleText(const mavlink::VehicleState& v) {
  if (!v.connected) return v.last_heartbeat_s < 0 ? "no autopilot yet" : "LINK LOST";
  return fmt::format("{} {} {}", mavlink::AutopilotFlavorName(v.flavor), v.mode, v.armed ? "armed" : "disarmed");
}

// One line a second: where the flight is and what was sent.
void PrintStatus(const LiveFlightArgs& args, const FlightTick& tick, const FrameResult& last, double elapsed_s,
                 const CameraCounters& camera, int route_segments) {
  const std::string where = last.mode == NavigatorMode::kRepeating
                                ? fmt::format("seg {}/{} {}", last.segment, route_segments, RepeatStateName(last.state))
                                : fmt::format("{} keyframes", last.keyframes);
  const std::string sent = tick.sent
                               ? fmt::format("fwd {:.2f} up {:.2f} yaw {:+.1f} deg/s", tick.sent_command.forward_mps,
                                             tick.sent_command.vertical_mps, tick.sent_command.yaw_rate_dps)
                               : std::string("nothing sent");
  std::cerr << fmt::format(
      "{} {:6.1f} s | {} | {} | {} | {} | frames {} (dropped {})\n", args.verb, elapsed_s, VehicleText(tick.vehicle),
      where, sent, tick.gate.reason.empty() ? "commanding" : tick.gate.reason, camera.delivered, camera.dropped);
}

// A gate reason without its figures ("no camera frame for 0.52 s" and
// "... 0.61 s" are one reason).
std::string ReasonKind(const std::string& reason) {
  std::string kind;
  for (char c : reason) {
    if ((c < '0' || c > '9') && c != '.') kind += c;
  }
  return kind;
}

}  // namespace

Status OpenLiveFlight(const LiveFlightArgs& args, std::unique_ptr<mavlink::VehicleLink>* link, CameraSource* camera) {
  std::unique_ptr<mavlink::Transport> transport;
  Status status = mavlink::OpenTransport(args.mavlink, &transport);
  if (!status.ok()) return status;
  *link = std::make_unique<mavlink::VehicleLink>(std::move(transport));
  CameraOptions options;
  options.source = args.camera;
  options.max_pixels = MaxImagePixels();
  return camera->Open(options);
}

LiveFlightResult RunLiveFlight(const LiveFlightArgs& args, Navigator* navigator, mavlink::VehicleLink* link,
                               CameraSource* camera, RepeatCsv* csv) {
  FlightOptions options;
  options.set_mode = args.set_mode;
  options.arm = args.arm;
  options.takeoff_height_m = args.takeoff_height_m;
  options.hover_after_stop_s = navigator->mode() == NavigatorMode::kRepeating ? args.hover_after_stop_s : 0;
  Flight flight(navigator, link, camera, options);
  const auto route = navigator->repeat_route();
  StopOnSignal stop_on_signal;
  LiveFlightResult result;
  const double start = SteadySeconds();
  double next_status = start;
  FrameResult last;
  mavlink::GateAction last_action = mavlink::GateAction::kSilent;
  std::string last_reason_kind;
  while (flight.end() == FlightEnd::kRunning) {
    if (stop_on_signal.TakeRequest()) flight.RequestStop();
    if (args.max_seconds > 0 && SteadySeconds() - start > args.max_seconds) flight.RequestStop();
    const FlightTick tick = flight.Step(std::chrono::milliseconds(20));
    if (!tick.problem.ok()) result.problems.Report(tick.problem.message());
    if (tick.frame) {
      ++result.frames;
      if (!tick.result.status.ok()) result.frame_problems.Report(tick.result.status.message());
      // A teach whose route cannot be written ends; committed keyframes stay.
      if (tick.result.mode == NavigatorMode::kTeaching && tick.result.status.code() == StatusCode::kIoError) {
        result.failure = tick.result.status;
        flight.RequestStop();
      }
      if (csv != nullptr) csv->Row(result.frames - 1, fmt::format("camera frame {}", tick.frame_number), tick.result);
      last = tick.result;
      result.keyframes = last.keyframes;
      if (last.mode == NavigatorMode::kRepeating && last.status.ok()) {
        result.frames_not_tracking +=
            last.state == RepeatState::kLost || last.state == RepeatState::kRelocalizing ? 1 : 0;
        result.frames_equalized += last.equalized ? 1 : 0;
      }
    }
    result.setpoints += tick.sent ? 1 : 0;
    // Each change between commanding, hovering and silence is said at once
    // (the status line comes only once a second).
    if (tick.gate.action != last_action || ReasonKind(tick.gate.reason) != last_reason_kind) {
      last_action = tick.gate.action;
      last_reason_kind = ReasonKind(tick.gate.reason);
      std::cerr << fmt::format("{} {:6.1f} s: {}\n", args.verb, SteadySeconds() - start,
                               tick.gate.reason.empty() ? "commanding" : tick.gate.reason);
    }
    if (SteadySeconds() >= next_status) {
      PrintStatus(args, tick, last, SteadySeconds() - start, camera->counters(), route ? route->segments : 0);
      next_status += 1.0;
    }
  }
  result.end = flight.end();
  result.end_reason = flight.end_reason();
  result.final_state = last.state;
  result.final_segment = last.segment;
  result.seconds = SteadySeconds() - start;
  result.camera = camera->counters();
  result.link = link->counters();
  return result;
}

namespace {

int RunFly(const LiveFlightArgs& args) {
  NavigatorOptions options;
  options.repeat.speed.cruise_speed_mps = args.cruise_speed_mps;
  // PX4 and ArduPilot fly velocity set-points over the ground on their own
  // estimate; a second integrator on the same error would only fight
  // theirs. Their ground velocity still reaches the route odometer.
  options.ground_velocity.enabled = false;
  Navigator navigator(options);
  Status status = navigator.Check();
  if (!status.ok()) return Fail(status);
  status = args.start_segment >= 0 ? navigator.StartRepeat(args.route, args.start_segment)
                                   : navigator.StartRepeat(args.route);
  if (!status.ok()) return Fail(status);
  std::unique_ptr<mavlink::VehicleLink> link;
  CameraSource camera;
  status = OpenLiveFlight(args, &link, &camera);
  if (!status.ok()) return Fail(status);
  std::error_code error;
  std::filesystem::create_directories(args.out, error);
  RepeatCsv csv;
  status = csv.Open((std::filesystem::path(args.out) / "repeat.csv").string());
  if (!status.ok()) return Fail(status);
  std::cerr << fmt::format("retrace fly: {} -> {}; camera {}\n", args.route, link->Describe(), camera.Describe());
  const LiveFlightResult result = RunLiveFlight(args, &navigator, link.get(), &camera, &csv);
  csv.Close();
  result.problems.PrintRest();
  result.frame_problems.PrintRest();
  const bool completed = result.end == FlightEnd::kRouteFinished;
  if (args.json) {
    std::cout << nlohmann::json{{"completed", completed},
                                {"end", FlightEndName(result.end)},
                                {"end_reason", result.end_reason},
                                {"seconds", result.seconds},
                                {"frames", result.frames},
                                {"frame_errors", result.frame_problems.count()},
                                {"frames_not_tracking", result.frames_not_tracking},
                                {"frames_equalized", result.frames_equalized},
                                {"link_problems", result.problems.count()},
                                {"camera_dropped", result.camera.dropped},
                                {"setpoints", result.setpoints},
                                {"final_state", RepeatStateName(result.final_state)},
                                {"final_segment", result.final_segment},
                                {"link_bad_checksums", result.link.bad_checksums},
                                {"peak_rss_mb", PeakResidentMb()}}
                     .dump()
              << "\n";
  } else {
    std::cout << fmt::format(
        "{}: {} after {:.1f} s ({}); {} frames, {} set-points; wrote {}/repeat.csv; peak "
        "{:.1f} MB resident\n",
        completed ? "completed" : "NOT COMPLETED", FlightEndName(result.end), result.seconds, result.end_reason,
        result.frames, result.setpoints, args.out, PeakResidentMb());
  }
  return completed ? kExitOk : kExitFailure;
}

}  // namespace

void AddLiveFlightOptions(CLI::App* cmd, LiveFlightArgs* args) {
  cmd->add_option("--camera", args->camera,
                  "Camera: a V4L2 index (0) or device, a GStreamer pipeline ending in appsink, an RTSP/UDP URL, an "
                  ".sdp file, or a video file (a dry run, played at its own frame rate)");
  cmd->add_option("--mavlink", args->mavlink,
                  "Autopilot link: udpin://:PORT, udpout://HOST:PORT or serial:DEVICE:BAUD");
}

void AddFlyCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<LiveFlightArgs>();
  args->verb = "fly";
  CLI::App* cmd = app.add_subcommand(
      "fly",
      "Repeat a route on board: live camera in, MAVLink velocity set-points out (PX4 OFFBOARD, ArduPilot GUIDED)");
  cmd->add_option("--route", args->route, "Route file from `retrace teach`")->required();
  AddLiveFlightOptions(cmd, args.get());
  cmd->get_option("--camera")->required();
  cmd->get_option("--mavlink")->required();
  cmd->add_option("--out", args->out, "Folder for repeat.csv")->capture_default_str();
  cmd->add_option("--start-segment", args->start_segment, "Known start segment (default: localize globally)")
      ->check(NonNegative());
  cmd->add_flag("--set-mode", args->set_mode,
                "Ask the autopilot for OFFBOARD (PX4) or GUIDED (ArduPilot) once armed; otherwise the pilot switches");
  cmd->add_flag("--arm", args->arm, "Ask the autopilot to arm; otherwise the pilot arms");
  cmd->add_option("--takeoff", args->takeoff_height_m,
                  "Arm and take off to this height above home (m) before asking for control (ArduPilot: in GUIDED, "
                  "which it asks for); otherwise the pilot takes off")
      ->check(FiniteIn(0.5, 100));
  cmd->add_option("--hover-after-stop", args->hover_after_stop_s,
                  "Seconds of hover after Ctrl-C or the route's end, before retrace stops sending")
      ->check(FiniteIn(0, 60))
      ->capture_default_str();
  cmd->add_option("--max-seconds", args->max_seconds, "Stop (hover, then end) after this long; 0 = no limit")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--cruise-speed", args->cruise_speed_mps, "Forward speed where the route is well matched (m/s)")
      ->check(FiniteIn(0.1, 10))
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print one JSON object at the end");
  cmd->callback([args, exit_code] { *exit_code = RunFly(*args); });
}

}  // namespace retrace::cli

// `retrace repeat`: replays a recorded flight through the navigator (the
// repeat engine and its velocity loop, as in flight), frame by frame, and
// writes what it decided.
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/plots.h"
#include "apps/retrace/repeat_csv.h"
#include "apps/retrace/repeat_flags.h"
#include "apps/retrace/route_commands.h"
#include "apps/retrace/telemetry_csv.h"
#include "retrace/core/angles.h"
#include "retrace/core/process_memory.h"
#include "retrace/core/statistics.h"
#include "retrace/navigator/navigator.h"
#include "retrace/navigator/navigator_options.h"

namespace retrace::cli {
namespace {

struct RepeatArgs {
  std::string route;
  std::string images;
  std::string telemetry;
  std::string out = "repeat";
  int start_segment = -1;
  double frame_rate_hz = 20;  // of the folder's images when no telemetry gives their stamps
  bool paper = false;
  int min_matches = RepeatOptions{}.min_matches;
  SteeringMatches steering = RepeatOptions{}.steering;
  bool json = false;
};

NavigatorOptions RepeatNavigatorOptions(const RepeatArgs& args) {
  NavigatorOptions options;
  RepeatOptions& repeat = options.repeat;
  repeat.min_matches = args.min_matches;
  repeat.steering = args.steering;
  repeat.speed.confident_matches = std::max(repeat.speed.confident_matches, args.min_matches);
  if (args.paper) {
    repeat.tracking.localizer.method = LocalizationMethod::kMethodIII;
    repeat.tracking.sequential = false;
  }
  return options;
}

// The frames to replay: the telemetry rows when given, else every image of
// the folder with the heading and height taught at the start (only the
// visual terms steer then).
Status ReplayRows(const RepeatArgs& args, const RepeatRouteSummary& route, std::vector<TelemetryRow>* rows) {
  if (!args.telemetry.empty()) return ReadTelemetryCsv(args.telemetry, rows);
  std::vector<std::string> paths;
  Status status = ListImages(args.images, &paths);
  if (!status.ok()) return status.WithContext("--images");
  for (std::size_t i = 0; i < paths.size(); ++i) {
    TelemetryRow row;
    row.image = std::filesystem::path(paths[i]).filename().string();
    row.telemetry = {static_cast<double>(i) / args.frame_rate_hz, route.start_heading_deg, route.start_altitude_m};
    row.line = static_cast<int>(i) + 1;
    rows->push_back(row);
  }
  return Status::Ok();
}

int RunRepeat(const RepeatArgs& args) {
  Navigator navigator(RepeatNavigatorOptions(args));
  Status status = navigator.Check();
  if (!status.ok()) return Fail(status);
  status = args.start_segment >= 0 ? navigator.StartRepeat(args.route, args.start_segment)
                                   : navigator.StartRepeat(args.route);
  if (!status.ok()) return Fail(status);
  const RepeatRouteSummary route = *navigator.repeat_route();
  std::vector<TelemetryRow> rows;
  status = ReplayRows(args, route, &rows);
  if (!status.ok()) return Fail(status);

  std::error_code error;
  std::filesystem::create_directories(args.out, error);
  const std::filesystem::path dir(args.out);
  RepeatCsv csv;
  status = csv.Open((dir / "repeat.csv").string());
  if (!status.ok()) return Fail(status);
  Series segment{"segment", {}, {}, SeriesColour(0)};
  Series heading{"desired heading - current (deg)", {}, {}, SeriesColour(1)};
  Series height{"desired height - current (m x 10)", {}, {}, SeriesColour(2)};
  Series speed{"forward speed (m/s x 10)", {}, {}, SeriesColour(3)};
  std::map<std::string, int> states;
  std::vector<double> step_ms;
  int errors = 0;
  std::string first_error;
  RepeatState final_state = RepeatState::kRelocalizing;
  int final_segment = -1;
  {
    ProgressBar progress("repeat", static_cast<int>(rows.size()));
    for (std::size_t i = 0; i < rows.size(); ++i) {
      progress.Advance();
      const TelemetryRow& row = rows[i];
      cv::Mat image;
      status = ReadImage((std::filesystem::path(args.images) / row.image).string(), &image);
      FrameResult step;
      if (status.ok()) {
        navigator.OnTelemetry(row.telemetry);
        step = navigator.OnFrame(image, row.telemetry.timestamp);
      } else {
        step.status = status;
        step.state = final_state;
        step.segment = final_segment;
      }
      final_state = step.state;
      final_segment = step.segment;
      const std::string message = step.status.ok() ? "" : step.status.message();
      errors += step.status.ok() ? 0 : 1;
      if (!step.status.ok() && first_error.empty()) first_error = row.image + ": " + message;
      ++states[RepeatStateName(step.state)];
      if (step.status.ok()) step_ms.push_back(step.milliseconds);
      csv.Row(i, row.image, step);
      const double t = static_cast<double>(i);
      segment.x.push_back(t);
      segment.y.push_back(step.segment);
      if (step.status.ok()) {
        heading.x.push_back(t);
        heading.y.push_back(AngleDifferenceDegrees(step.desired_heading_deg, row.telemetry.heading_deg));
        height.x.push_back(t);
        height.y.push_back(10 * (step.desired_height_m - row.telemetry.altitude_m));
        speed.x.push_back(t);
        speed.y.push_back(10 * step.forward_speed_mps);
      }
      if (step.state == RepeatState::kFinished) break;
    }
  }
  csv.Close();
  // A run that produced nothing says so first, not through a plot that has
  // no points to draw.
  if (errors > 0 && errors == static_cast<int>(segment.x.size())) {
    return Fail(
        fmt::format("none of the {} frames could be used; the first because: {} (every frame's reason is in "
                    "{}/repeat.csv)",
                    errors, first_error, args.out));
  }
  status =
      WriteLinePlot((dir / "segments.png").string(), {segment}, {"Segment of the route per frame", "frame", "segment"});
  if (status.ok()) {
    status = WriteLinePlot((dir / "commands.png").string(), {heading, height, speed},
                           {"Commands per frame (relative to the vehicle's telemetry)", "frame", "command"});
  }
  if (!status.ok()) return Fail(status);
  const double median = Median(step_ms);
  nlohmann::json out = {{"frames", segment.x.size()},
                        {"errors", errors},
                        {"states", states},
                        {"final_state", RepeatStateName(final_state)},
                        {"final_segment", segment.y.empty() ? -1 : segment.y.back()},
                        {"segments", route.segments},
                        {"step_ms", median},
                        {"peak_rss_mb", PeakResidentMb()}};
  if (args.json) {
    std::cout << out.dump() << "\n";
  } else {
    std::cout << fmt::format(
        "{} frames, {} errors, final state {} in segment {} of {}; median step {:.2f} ms\n"
        "wrote {}/repeat.csv, segments.png, commands.png\n",
        segment.x.size(), errors, RepeatStateName(final_state), out["final_segment"].get<double>(), route.segments,
        median, args.out);
  }
  return kExitOk;
}

}  // namespace

void AddRepeatCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<RepeatArgs>();
  CLI::App* cmd = app.add_subcommand("repeat", "Replay a recorded flight through the repeat engine");
  cmd->add_option("--route", args->route, "Route file from `retrace teach`")->required();
  cmd->add_option("--images", args->images, "Folder of the flight's images")->required();
  cmd->add_option("--telemetry", args->telemetry,
                  "CSV image,timestamp,heading_deg,altitude_m (default: every image, taught heading/height)");
  cmd->add_option("--frame-rate", args->frame_rate_hz,
                  "Without --telemetry: the images' rate (Hz), which stamps them; give the rate the walk or flight "
                  "was recorded at, as the segment tracker expects the taught pace")
      ->check(FiniteIn(0.01, 1000.0))
      ->capture_default_str();
  cmd->add_option("--out", args->out, "Folder for repeat.csv, segments.png, commands.png")->capture_default_str();
  cmd->add_option("--start-segment", args->start_segment, "Known start segment (default: localize globally)")
      ->check(NonNegative());
  cmd->add_option("--min-matches", args->min_matches,
                  "Fewer surviving matches with the segment's end keyframe than this = lost")
      ->check(CLI::Range(4, 100000))
      ->capture_default_str();
  AddSteeringOption(cmd, &args->steering);
  cmd->add_flag("--paper", args->paper, "The paper's configuration: Method III, no sequential filter");
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunRepeat(*args); });
}

}  // namespace retrace::cli

// `retrace sim teach | repeat | demo`: the closed-loop simulator. The
// navigator is the same RepeatEngine a real flight uses, fed rendered
// frames and noisy sensors; ground truth only scores it.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/plots.h"
#include "apps/retrace/sim_command.h"
#include "retrace/sim/simulation.h"

namespace retrace::cli {
namespace {

namespace fs = std::filesystem;

struct SimArgs {
  std::string world_file;
  std::string out = "sim-out";
  std::string route;  // default OUT/route.db
  std::string scenario = "nominal";
  double min_match_fraction = 0.15;
  double eta1 = FunnelLaneOptions{}.eta1;
  bool json = false;
};

Status Options(const SimArgs& args, sim::SimOptions* options) {
  options->repeat.cruise_speed_mps = 1.0;
  options->teach.min_match_fraction = args.min_match_fraction;
  options->repeat.control.eta1 = args.eta1;
  if (!args.world_file.empty()) {
    Status status = sim::ReadWorldOptions(args.world_file, &options->world);
    if (!status.ok()) return status;
  }
  return options->Check();
}

std::string RoutePath(const SimArgs& args) {
  return args.route.empty() ? (fs::path(args.out) / "route.db").string() : args.route;
}

Status WriteTruth(const std::string& path, const std::vector<sim::Sample>& samples) {
  std::ofstream out(path);
  if (!out) return Status::IoError("cannot write " + path);
  out << "time_s,x,y,z,heading_deg,segment,state\n";
  for (const sim::Sample& s : samples) {
    out << fmt::format("{:.3f},{:.4f},{:.4f},{:.4f},{:.3f},{},{}\n", s.time_s, s.position.x, s.position.y,
                       s.position.z, s.heading_deg, s.segment, s.state);
  }
  return Status::Ok();
}

Status ReadTruth(const std::string& path, std::vector<sim::Sample>* samples) {
  std::ifstream in(path);
  if (!in) return Status::NotFound("no taught ground truth at " + path + " (run `retrace sim teach` first)");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    sim::Sample s;
    double segment = 0;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &s.time_s, &s.position.x, &s.position.y,
                    &s.position.z, &s.heading_deg, &segment) != 6) {
      return Status::CorruptData(path + ": cannot read '" + line + "'");
    }
    s.segment = static_cast<int>(segment);
    samples->push_back(s);
  }
  if (samples->size() < 2) return Status::CorruptData(path + " holds no path");
  return Status::Ok();
}

nlohmann::json Metrics(const sim::RepeatRun& run) {
  return {{"scenario", sim::ScenarioName(run.scenario)},
          {"completed", run.completed},
          {"time_s", run.time_s},
          {"frames", run.frames},
          {"control_rate_hz", run.control_rate_hz},
          {"step_ms", run.step_ms},
          {"cross_track_mean_m", run.cross_track_mean_m},
          {"cross_track_p95_m", run.cross_track_p95_m},
          {"cross_track_max_m", run.cross_track_max_m},
          {"altitude_rms_m", run.altitude_rms_m},
          {"yaw_error_mean_deg", run.yaw_error_mean_deg},
          {"recovery_s", run.recovery_s}};
}

Status WriteReport(const fs::path& dir, const std::vector<sim::Sample>& taught, const sim::RepeatRun& run,
                   const nlohmann::json& metrics) {
  Series taught_top{"taught", {}, {}, SeriesColour(0)}, repeated_top{"repeated", {}, {}, SeriesColour(3)};
  Series taught_side{"taught", {}, {}, SeriesColour(0)}, repeated_side{"repeated", {}, {}, SeriesColour(3)};
  for (const sim::Sample& s : taught) {
    taught_top.x.push_back(s.position.x);
    taught_top.y.push_back(s.position.y);
    taught_side.x.push_back(s.time_s);
    taught_side.y.push_back(s.position.z);
  }
  for (const sim::Sample& s : run.path) {
    repeated_top.x.push_back(s.position.x);
    repeated_top.y.push_back(s.position.y);
    repeated_side.x.push_back(s.time_s * taught.back().time_s / std::max(run.time_s, 1e-9));
    repeated_side.y.push_back(s.position.z);
  }
  Status status = WriteLinePlot((dir / "top_view.png").string(), {taught_top, repeated_top},
                                {"Top view: taught vs repeated path", "x east (m)", "y north (m)"}, 800, 700);
  if (status.ok()) {
    status = WriteLinePlot((dir / "side_view.png").string(), {taught_side, repeated_side},
                           {"Altitude along the route (repeat time scaled to teach time)", "teach time (s)",
                            "altitude (m)"});
  }
  Series error{"cross-track error (m)", {}, run.cross_track_m, SeriesColour(1)};
  for (std::size_t i = 0; i < run.cross_track_m.size(); ++i) error.x.push_back(run.path[i].time_s);
  Series segment{"segment / 10", {}, {}, SeriesColour(2)};
  for (const sim::Sample& s : run.path) {
    segment.x.push_back(s.time_s);
    segment.y.push_back(s.segment / 10.0);
  }
  if (status.ok()) {
    status = WriteLinePlot((dir / "errors.png").string(), {error, segment},
                           {"Cross-track error and segment over time", "repeat time (s)", "m / segment"});
  }
  if (!status.ok()) return status;
  std::ofstream html(dir / "index.html");
  html << "<!doctype html><html><head><meta charset='utf-8'><title>retrace simulated repeat</title>"
          "<style>body{font-family:sans-serif;margin:2em}td,th{padding:4px 10px;text-align:right}</style>"
          "</head><body><h1>retrace: simulated teach and repeat</h1><table>";
  for (auto it = metrics.begin(); it != metrics.end(); ++it) {
    html << "<tr><th>" << it.key() << "</th><td>" << it.value().dump() << "</td></tr>";
  }
  html << "</table><p><img src='top_view.png'></p><p><img src='side_view.png'></p>"
          "<p><img src='errors.png'></p><p>Data: repeat_truth.csv, teach_truth.csv</p></body></html>\n";
  return html ? Status::Ok() : Status::IoError("cannot write " + (dir / "index.html").string());
}

int Teach(const SimArgs& args, std::vector<sim::Sample>* taught) {
  sim::SimOptions options;
  Status status = Options(args, &options);
  if (!status.ok()) return Fail(status);
  fs::create_directories(args.out);
  std::cerr << "sim teach: flying the route and recording keyframes...\n";
  const sim::TeachRun run = sim::SimulateTeach(options, RoutePath(args));
  if (!run.status.ok()) return Fail(run.status);
  status = WriteTruth((fs::path(args.out) / "teach_truth.csv").string(), run.path);
  if (!status.ok()) return Fail(status);
  std::cerr << fmt::format("sim teach: {} keyframes from {} frames ({:.1f} s), render {:.2f} ms/frame\n",
                           run.keyframes, run.frames, run.path.back().time_s, run.render_ms);
  *taught = run.path;
  return kExitOk;
}

int Repeat(const SimArgs& args, const std::vector<sim::Sample>& taught, sim::Scenario scenario) {
  sim::SimOptions options;
  Status status = Options(args, &options);
  if (!status.ok()) return Fail(status);
  std::cerr << fmt::format("sim repeat ({}): flying the route back...\n", sim::ScenarioName(scenario));
  const sim::RepeatRun run = sim::SimulateRepeat(options, RoutePath(args), taught, scenario);
  if (!run.status.ok()) return Fail(run.status);
  const fs::path dir = fs::path(args.out) / sim::ScenarioName(scenario);
  fs::create_directories(dir);
  status = WriteTruth((dir / "repeat_truth.csv").string(), run.path);
  const nlohmann::json metrics = Metrics(run);
  if (status.ok()) status = WriteReport(dir, taught, run, metrics);
  if (!status.ok()) return Fail(status);
  if (args.json) {
    std::cout << metrics.dump() << "\n";
  } else {
    std::cout << fmt::format(
        "{}: {} in {:.1f} s; cross-track mean {:.2f} m, p95 {:.2f} m, max {:.2f} m; altitude RMS {:.2f} m; "
        "yaw error {:.1f} deg; {:.1f} Hz control, step {:.2f} ms\nreport: {}/index.html\n",
        sim::ScenarioName(scenario), run.completed ? "completed" : "NOT completed", run.time_s,
        run.cross_track_mean_m, run.cross_track_p95_m, run.cross_track_max_m, run.altitude_rms_m,
        run.yaw_error_mean_deg, run.control_rate_hz, run.step_ms, dir.string());
  }
  return run.completed ? kExitOk : Fail("the simulated repeat did not reach the end of the route");
}

sim::Scenario ParseScenario(const std::string& name) {
  if (name == "start-offset") return sim::Scenario::kStartOffset;
  if (name == "kidnapped") return sim::Scenario::kKidnapped;
  if (name == "collision") return sim::Scenario::kCollision;
  return sim::Scenario::kNominal;
}

void CommonOptions(CLI::App* cmd, SimArgs* args) {
  cmd->add_option("--world", args->world_file, "World JSON file (seed, rocks, trees, route waypoints)");
  cmd->add_option("--out", args->out, "Folder for the route, ground truth and reports")->capture_default_str();
  cmd->add_option("--route", args->route, "Route file (default OUT/route.db)");
  cmd->add_option("--min-match-fraction", args->min_match_fraction,
                  "Teach: a new keyframe when fewer of the last keyframe's features match (20 Hz frames "
                  "change little, so the simulator keys more densely than a hand-held walk)")
      ->capture_default_str();
  cmd->add_option("--eta1", args->eta1, "Repeat: trust in vision against the magnetometer (Eq. 14)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print one JSON object with the metrics");
}

}  // namespace

void AddSimCommand(CLI::App& app, int* exit_code) {
  CLI::App* sim = app.add_subcommand("sim", "Closed-loop simulator: teach and repeat a route headless (EGL)");
  sim->require_subcommand(1);
  auto args = std::make_shared<SimArgs>();
  CLI::App* teach = sim->add_subcommand("teach", "A scripted pilot flies the world's route and records it");
  CommonOptions(teach, args.get());
  teach->callback([args, exit_code] {
    std::vector<sim::Sample> taught;
    *exit_code = Teach(*args, &taught);
  });
  CLI::App* repeat = sim->add_subcommand("repeat", "Fly a taught route with the repeat engine in the loop");
  CommonOptions(repeat, args.get());
  repeat->add_option("--scenario", args->scenario, "nominal, start-offset, kidnapped or collision")
      ->check(CLI::IsMember({"nominal", "start-offset", "kidnapped", "collision"}))
      ->capture_default_str();
  repeat->callback([args, exit_code] {
    std::vector<sim::Sample> taught;
    const Status status = ReadTruth((fs::path(args->out) / "teach_truth.csv").string(), &taught);
    *exit_code = status.ok() ? Repeat(*args, taught, ParseScenario(args->scenario)) : Fail(status);
  });
  CLI::App* demo = sim->add_subcommand("demo", "Teach, then a nominal repeat, then the report");
  CommonOptions(demo, args.get());
  demo->callback([args, exit_code] {
    std::vector<sim::Sample> taught;
    *exit_code = Teach(*args, &taught);
    if (*exit_code == kExitOk) *exit_code = Repeat(*args, taught, sim::Scenario::kNominal);
  });
}

}  // namespace retrace::cli

// `retrace sim teach | repeat | demo | vehicle | batch`: the closed-loop simulator.
// The navigator is the same RepeatEngine a real flight uses, fed rendered
// frames and noisy sensors; ground truth only scores it.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <iterator>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <thread>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/retrace/child_jobs.h"
#include "apps/retrace/cli_support.h"
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/repeat_flags.h"
#include "apps/retrace/sim_command.h"
#include "apps/retrace/sim_report.h"
#include "apps/retrace/sim_vehicle_command.h"
#include "retrace/sim/simulation.h"

namespace retrace::cli {
namespace {

namespace fs = std::filesystem;

struct SimArgs {
  std::string world_file;
  // A world seed of its own: that seed's scenery and the route it draws
  // (teach, repeat, demo, vehicle; a batch has --seeds).
  std::optional<std::uint64_t> seed;
  // batch: every seed flies the built-in route instead of drawing its own.
  bool demo_route = false;
  std::string out = "sim-out";
  std::string route;  // default OUT/route.db
  std::string scenario = "nominal";
  std::string seeds = "1,2,3";
  std::string scenarios = "all";
  double min_match_fraction = 0.13;  // about 55 keyframes on the default route, as the paper's
  double max_height_change_m = TeachOptions{}.max_height_change_m;
  double eta1 = FunnelLaneOptions{}.eta1;
  double cruise_speed_mps = 1.0;  // the teach pilot's speed
  bool heading_cue = true;
  bool ground_speed = sim::SensorOptions{}.ground_speed;
  bool ground_loop = GroundVelocityLoopOptions{}.enabled;
  double ground_loop_proportional = GroundVelocityLoopOptions{}.proportional;
  double ground_loop_integral = GroundVelocityLoopOptions{}.integral_per_s;
  double ground_loop_drift = GroundVelocityLoopOptions{}.drift_gain_per_s;
  bool lateral = LateralOffsetOptions{}.enabled;
  LateralCue lateral_cue = LateralOffsetOptions{}.cue;
  bool sensor_bias = false;
  bool height_evidence = false;
  bool height_veto = false;
  SteeringMatches steering = RepeatOptions{}.steering;
  double backtrack_margin = SegmentTrackerOptions{}.backtrack_margin;
  double turn_overdue_after = SpeedPolicyOptions{}.turn_overdue_after;
  double approach_overdue_after = ReachOptions{}.approach_overdue_after;
  double before_turn_size_gate = ReachOptions{}.before_turn_size_gate;
  double final_expansion = ReachOptions{}.final_expansion;
  double final_after_flown = ReachOptions{}.final_after_flown;
  double climb_height_within = ClimbOnTheSpotOptions{}.height_within_m;
  int cue_check_below_matches = HeadingGuideOptions{}.check_below_matches;
  double distance_factor = MatchFilterOptions{}.distance_factor;
  bool loose_steering = LooseSteeringOptions{}.enabled;
  ExposureRegion exposure_region = ExposureOptions{}.region;
  double equalize_below = ExposureOptions{}.equalize_below;
  bool expansion_before_turns = ReachOptions{}.expansion_before_turns;
  int camera_width = sim::CameraOptions{}.width;
  int camera_height = sim::CameraOptions{}.height;
  double diagonal_fov_deg = sim::CameraOptions{}.diagonal_fov_deg;
  bool json = false;
  // batch: flights at once (one process per seed), and a JSON line per
  // flight as it finishes.
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool jsonl = false;
  // batch: fly the route a seed's folder already holds when it was taught
  // as this batch would teach it (TeachKey), instead of teaching it again.
  bool reuse_teach = false;
};

// The options a batch's child process needs to fly as its parent would.
std::vector<std::string> CommonArguments(const SimArgs& args) {
  const std::pair<const char*, std::string> valued[] = {
      {"--min-match-fraction", fmt::format("{}", args.min_match_fraction)},
      {"--max-height-change", fmt::format("{}", args.max_height_change_m)},
      {"--eta1", fmt::format("{}", args.eta1)},
      {"--cruise-speed", fmt::format("{}", args.cruise_speed_mps)},
      {"--cue-check-below-matches", std::to_string(args.cue_check_below_matches)},
      {"--backtrack-margin", fmt::format("{}", args.backtrack_margin)},
      {"--turn-overdue-after", fmt::format("{}", args.turn_overdue_after)},
      {"--approach-overdue-after", fmt::format("{}", args.approach_overdue_after)},
      {"--before-turn-size-gate", fmt::format("{}", args.before_turn_size_gate)},
      {"--final-expansion", fmt::format("{}", args.final_expansion)},
      {"--final-after-flown", fmt::format("{}", args.final_after_flown)},
      {"--ground-loop-proportional", fmt::format("{}", args.ground_loop_proportional)},
      {"--ground-loop-integral", fmt::format("{}", args.ground_loop_integral)},
      {"--ground-loop-drift", fmt::format("{}", args.ground_loop_drift)},
      {"--climb-height-within", fmt::format("{}", args.climb_height_within)},
      {"--distance-factor", fmt::format("{}", args.distance_factor)},
      {"--exposure-region", ExposureRegionName(args.exposure_region)},
      {"--equalize-below", fmt::format("{}", args.equalize_below)},
      {"--steering", SteeringMatchesName(args.steering)},
      {"--lateral-cue", LateralCueName(args.lateral_cue)},
      {"--camera-width", std::to_string(args.camera_width)},
      {"--camera-height", std::to_string(args.camera_height)},
      {"--diagonal-fov", fmt::format("{}", args.diagonal_fov_deg)}};
  std::vector<std::string> out;
  for (const auto& [flag, value] : valued) out.insert(out.end(), {flag, value});
  if (!args.world_file.empty()) out.insert(out.end(), {"--world", args.world_file});
  if (!args.heading_cue) out.push_back("--no-heading-cue");
  if (!args.ground_speed) out.push_back("--no-ground-speed");
  if (!args.ground_loop) out.push_back("--no-ground-loop");
  if (args.demo_route) out.push_back("--demo-route");
  if (!args.lateral) out.push_back("--no-lateral");
  if (args.sensor_bias) out.push_back("--sensor-bias");
  if (args.height_evidence) out.push_back("--height-evidence");
  if (args.height_veto) out.push_back("--height-veto");
  if (args.loose_steering) out.push_back("--loose-steering");
  if (!args.expansion_before_turns) out.push_back("--no-expansion-before-turns");
  if (args.reuse_teach) out.push_back("--reuse-teach");
  return out;
}

// Issue 18: a seed draws its route too, unless the world file gives one or
// the built-in route is asked for.
void SeedTheWorld(const SimArgs& args, std::uint64_t seed, sim::WorldOptions* world) {
  world->seed = seed;
  world->route_from_seed = world->route.empty() && !args.demo_route;
}

Status Options(const SimArgs& args, sim::SimOptions* options) {
  options->navigator.repeat.speed.cruise_speed_mps = args.cruise_speed_mps;
  options->navigator.teach.min_match_fraction = args.min_match_fraction;
  options->navigator.teach.max_height_change_m = args.max_height_change_m;
  options->navigator.repeat.control.eta1 = args.eta1;
  options->navigator.repeat.heading.enabled = args.heading_cue;
  options->sensors.ground_speed = args.ground_speed;
  options->navigator.ground_velocity.enabled = args.ground_loop;
  options->navigator.ground_velocity.proportional = args.ground_loop_proportional;
  options->navigator.ground_velocity.integral_per_s = args.ground_loop_integral;
  options->navigator.ground_velocity.drift_gain_per_s = args.ground_loop_drift;
  options->navigator.repeat.heading.check_below_matches = args.cue_check_below_matches;
  options->navigator.repeat.lateral.enabled = args.lateral;
  options->navigator.repeat.lateral.cue = args.lateral_cue;
  options->navigator.repeat.sensor_bias.enabled = args.sensor_bias;
  if (args.height_evidence)
    options->navigator.repeat.tracking.height_sigma_m = SegmentTrackerOptions::kTriedHeightSigmaM;
  options->navigator.repeat.tracking.height_vetoes_steps_back = args.height_veto;
  options->navigator.repeat.tracking.backtrack_margin = args.backtrack_margin;
  options->navigator.repeat.speed.turn_overdue_after = args.turn_overdue_after;
  options->navigator.repeat.reach.approach_overdue_after = args.approach_overdue_after;
  options->navigator.repeat.reach.before_turn_size_gate = args.before_turn_size_gate;
  options->navigator.repeat.reach.final_expansion = args.final_expansion;
  options->navigator.repeat.reach.final_after_flown = args.final_after_flown;
  options->navigator.repeat.climbs.height_within_m = args.climb_height_within;
  options->navigator.repeat.tracking.localizer.filter.distance_factor = args.distance_factor;
  options->navigator.repeat.loose_steering.enabled = args.loose_steering;
  options->navigator.repeat.exposure.region = args.exposure_region;
  options->navigator.repeat.exposure.equalize_below = args.equalize_below;
  options->navigator.repeat.reach.expansion_before_turns = args.expansion_before_turns;
  options->navigator.repeat.steering = args.steering;
  options->camera.width = args.camera_width;
  options->camera.height = args.camera_height;
  options->camera.diagonal_fov_deg = args.diagonal_fov_deg;
  if (!args.world_file.empty()) {
    Status status = sim::ReadWorldOptions(args.world_file, &options->world);
    if (!status.ok()) return status;
  }
  if (args.seed) SeedTheWorld(args, *args.seed, &options->world);
  return options->Check();
}

std::string RoutePath(const SimArgs& args) {
  return args.route.empty() ? (fs::path(args.out) / "route.db").string() : args.route;
}

Status Teach(const sim::SimOptions& options, const std::string& out, const std::string& route,
             std::vector<sim::Sample>* taught) {
  fs::create_directories(out);
  std::cerr << fmt::format("sim teach (world seed {}): flying the route and recording keyframes...\n",
                           options.world.seed);
  const sim::TeachRun run = sim::SimulateTeach(options, route);
  if (!run.status.ok()) return run.status;
  Status status = WriteTruth((fs::path(out) / "teach_truth.csv").string(), run.path);
  if (!status.ok()) return status;
  std::cerr << fmt::format(
      "sim teach: {} keyframes from {} frames ({:.1f} s), render {:.2f} ms/frame; route {:.0f} m, {} legs, "
      "{} climbs in place, {} crossings, {}\n",
      run.keyframes, run.frames, run.path.back().time_s, run.render_ms, run.route.length_m, run.route.legs,
      run.route.climbs_in_place, run.route.crossings, sim::LandscapeName(run.landscape));
  *taught = run.path;
  return Status::Ok();
}

Status Repeat(const sim::SimOptions& options, const std::string& out, const std::string& route,
              const std::vector<sim::Sample>& taught, sim::Scenario scenario, sim::RepeatRun* run) {
  std::cerr << fmt::format("sim repeat ({}): flying the route back...\n", sim::ScenarioName(scenario));
  *run = sim::SimulateRepeat(options, route, taught, scenario);
  if (!run->status.ok()) return run->status;
  const fs::path dir = fs::path(out) / sim::ScenarioName(scenario);
  fs::create_directories(dir);
  Status status = WriteTruth((dir / "repeat_truth.csv").string(), run->path);
  if (status.ok()) status = WriteSteps((dir / "repeat_steps.csv").string(), *run);
  return status.ok() ? WriteRepeatReport(dir.string(), taught, *run) : status;
}

int PrintRepeat(const SimArgs& args, const sim::RepeatRun& run) {
  const std::string dir = (fs::path(args.out) / sim::ScenarioName(run.scenario)).string();
  if (args.json) {
    std::cout << RepeatMetrics(run).dump() << "\n";
  } else {
    std::cout << fmt::format(
        "{}: {} in {:.1f} s; end error {:.2f} m ({:+.2f} m in height), {:.1f} s beyond 1 m; cross-track mean "
        "{:.2f} m, p95 {:.2f} m, max {:.2f} m; altitude RMS {:.2f} m; yaw RMS {:.1f} deg; recovery {:.1f} s; "
        "{:.1f} Hz control, step {:.2f} ms, render {:.0f} fps\nreport: {}/index.html\n",
        sim::ScenarioName(run.scenario), run.completed ? "completed" : "NOT completed (" + run.verdict.why + ")",
        run.time_s, run.verdict.end_error_m, run.verdict.end_height_error_m, run.time_outside_1m_s,
        run.cross_track_mean_m, run.cross_track_p95_m, run.cross_track_max_m, run.altitude_rms_m, run.yaw_rms_deg,
        run.recovery_s, run.control_rate_hz, run.step_ms, run.render_fps, dir);
  }
  return run.completed ? kExitOk : Fail("the simulated repeat did not complete: " + run.verdict.why);
}

Status ParseList(const std::string& text, const std::string& what, std::vector<std::string>* items) {
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) items->push_back(item);
  }
  if (items->empty()) return Status::InvalidArgument("sim batch: no " + what + " in '" + text + "'");
  return Status::Ok();
}

Status ParseBatch(const SimArgs& args, std::vector<std::uint64_t>* seeds, std::vector<sim::Scenario>* scenarios) {
  std::vector<std::string> items;
  Status status = ParseList(args.seeds, "seeds", &items);
  if (!status.ok()) return status;
  for (const std::string& item : items) {
    std::size_t used = 0;
    unsigned long long seed = 0;
    try {
      seed = std::stoull(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size()) return Status::InvalidArgument("sim batch: '" + item + "' is not a seed (an integer)");
    seeds->push_back(seed);
  }
  if (args.scenarios == "all") {
    scenarios->assign(std::begin(sim::kAllScenarios), std::end(sim::kAllScenarios));
    return Status::Ok();
  }
  items.clear();
  status = ParseList(args.scenarios, "scenarios", &items);
  for (const std::string& item : items) {
    sim::Scenario scenario;
    if (!sim::ParseScenario(item, &scenario)) {
      return Status::InvalidArgument("sim batch: unknown scenario '" + item + "' (" + sim::ScenarioNames() + ")");
    }
    scenarios->push_back(scenario);
  }
  return status;
}

// The running program, even when its file was rebuilt or deleted since it
// started (the kernel keeps the image it runs): what a batch spawns its
// children from, so that they fly the same binary as the parent.
constexpr const char* kRunningProgram = "/proc/self/exe";

// Which binary is running, by its contents: a rebuilt renderer draws other
// frames, while a copy of the same build (or the same file touched) flies
// the same flights. Read through kRunningProgram, so a binary rebuilt while
// a batch runs is still named by what it was, not as "(deleted)".
nlohmann::json RunningBinary() {
  std::ifstream in(kRunningProgram, std::ios::binary);
  const std::string image(std::istreambuf_iterator<char>(in), {});
  // A read cut short names another binary, and the seed is taught again.
  if (!in.is_open() || image.empty()) return "unreadable";  // never reused (ReadEarlierTeach)
  return {image.size(), std::hash<std::string_view>{}(image)};
}

// What a seed's teach depends on: the world (the file's text, not its
// name), the keyframe rule, the camera, and the binary itself
// (RunningBinary). The repeat's own options are not in it: comparing them
// on one set of taught routes is what reusing a teach is for.
nlohmann::json TeachKey(const SimArgs& args, std::uint64_t seed) {
  nlohmann::json key = {{"seed", seed},
                        {"demo_route", args.demo_route},
                        {"min_match_fraction", args.min_match_fraction},
                        {"max_height_change_m", args.max_height_change_m},
                        {"camera", {args.camera_width, args.camera_height, args.diagonal_fov_deg}}};
  if (!args.world_file.empty()) {
    std::ifstream in(args.world_file, std::ios::binary);
    key["world"] = std::string(std::istreambuf_iterator<char>(in), {});
  }
  key["binary"] = RunningBinary();
  return key;
}

// --reuse-teach: the taught path of the route in `out`, when its teach.json
// holds `key`; false, with the reason on stderr, when it must be taught.
bool ReadEarlierTeach(const std::string& out, const nlohmann::json& key, std::vector<sim::Sample>* taught) {
  std::ifstream in(fs::path(out) / "teach.json");
  const nlohmann::json earlier = nlohmann::json::parse(in, nullptr, false);
  const char* why = !key["binary"].is_array() ? "this binary cannot be read to tell whether it taught the route"
                    : !in                     ? "no teach.json"
                    : earlier.is_discarded()  ? "teach.json is not valid JSON"
                    : earlier != key          ? "taught otherwise (teach.json differs)"
                                              : nullptr;
  if (why == nullptr && !fs::exists(fs::path(out) / "route.db")) why = "no route.db";
  Status status = why == nullptr ? ReadTruth((fs::path(out) / "teach_truth.csv").string(), taught) : Status::Ok();
  if (!status.ok()) why = "its teach_truth.csv cannot be read";
  if (why != nullptr) {
    std::cerr << fmt::format("sim batch: teaching {} again: {}\n", out, why);
    taught->clear();
    return false;
  }
  std::cerr << fmt::format("sim batch: reusing the teach in {} ({} taught samples)\n", out, taught->size());
  return true;
}

// Teaches the seed's route into `out` and records how (teach.json). The
// record goes before the teach and comes back only after it, so a teach
// that was killed is never taken for a finished one.
Status TeachSeed(const sim::SimOptions& options, const std::string& out, const nlohmann::json& key,
                 std::vector<sim::Sample>* taught) {
  std::error_code ignored;
  fs::remove(fs::path(out) / "teach.json", ignored);
  fs::remove(fs::path(out) / "route.db", ignored);
  Status status = Teach(options, out, (fs::path(out) / "route.db").string(), taught);
  if (!status.ok()) return status;
  const fs::path record = fs::path(out) / "teach.json", partial = fs::path(out) / "teach.json.partial";
  std::ofstream file(partial);
  file << key.dump() << "\n";
  file.close();
  if (!file) return Status::IoError("cannot write " + partial.string());
  fs::rename(partial, record, ignored);
  return ignored ? Status::IoError("cannot write " + record.string() + ": " + ignored.message()) : Status::Ok();
}

// One seed: its teach (or the one its folder holds, with --reuse-teach),
// then every scenario's repeat; a row per flight to `emit` as each one
// finishes.
void FlySeed(const SimArgs& args, sim::SimOptions options, std::uint64_t seed,
             const std::vector<sim::Scenario>& scenarios, const std::function<void(nlohmann::json)>& emit) {
  SeedTheWorld(args, seed, &options.world);
  const std::string out = (fs::path(args.out) / fmt::format("seed-{}", seed)).string();
  const std::string route = (fs::path(out) / "route.db").string();
  std::vector<sim::Sample> taught;
  const nlohmann::json key = TeachKey(args, seed);
  Status status =
      args.reuse_teach && ReadEarlierTeach(out, key, &taught) ? Status::Ok() : TeachSeed(options, out, key, &taught);
  for (sim::Scenario scenario : scenarios) {
    sim::RepeatRun run;
    if (status.ok()) status = Repeat(options, out, route, taught, scenario, &run);
    // The single-run metrics plus the batch's own keys; `fps` is the whole
    // loop's rate (render + engine), frames per wall-clock second.
    nlohmann::json row = RepeatMetrics(run);
    row["seed"] = seed;
    row["scenario"] = sim::ScenarioName(scenario);
    row["completed"] = status.ok() && run.completed;
    row["fps"] = run.control_rate_hz;
    if (!status.ok()) row["error"] = status.ToString();
    emit(row);
    if (!status.ok() && status.code() == StatusCode::kFailedPrecondition) return;  // no EGL: nothing will run
    status = Status::Ok();
  }
}

// A row for a flight a child process never reported (it crashed, or could
// not start): a failure with the reason, so nothing is silently missing.
nlohmann::json MissingRow(std::uint64_t seed, sim::Scenario scenario, const std::string& why) {
  // Every key a flown row has (RepeatMetrics), so reports and tables read
  // both alike; the figures stay at their zero.
  nlohmann::json row = RepeatMetrics(sim::RepeatRun{});
  row["seed"] = seed;
  row["scenario"] = sim::ScenarioName(scenario);
  row["completed"] = false;
  row["error"] = why;
  row["verdict"] = why;
  row["fps"] = 0.0;
  return row;
}

// A child's row as the report reads it: the keys it indexes with their
// types. Anything else (a stray line, a child of another version) is not
// taken for a flight.
bool IsFlightRow(const nlohmann::json& row) {
  return row.is_object() && row.contains("scenario") && row["scenario"].is_string() && row.contains("completed") &&
         row["completed"].is_boolean() && row.contains("seed") && row["seed"].is_number_unsigned();
}

// The seeds in parallel, one child process (`sim batch --seeds S --jsonl`)
// each; its stderr goes to OUT/seed-S/batch.log.
void FlySeedsInParallel(const SimArgs& args, const std::vector<std::uint64_t>& seeds,
                        const std::vector<sim::Scenario>& scenarios, const std::function<void(nlohmann::json)>& emit) {
  std::vector<ChildJob> jobs;
  for (std::uint64_t seed : seeds) {
    const fs::path folder = fs::path(args.out) / fmt::format("seed-{}", seed);
    fs::create_directories(folder);
    ChildJob job;
    job.argv = {
        kRunningProgram, "sim",    "batch", "--seeds", std::to_string(seed), "--scenarios", args.scenarios, "--out",
        args.out,        "--jobs", "1",     "--jsonl"};
    for (const std::string& arg : CommonArguments(args)) job.argv.push_back(arg);
    job.log_path = (folder / "batch.log").string();
    jobs.push_back(job);
  }
  std::vector<std::set<std::string>> reported(seeds.size());
  const std::vector<ChildOutcome> outcomes =
      RunChildJobs(jobs, args.jobs, [&](std::size_t job, const std::string& line) {
        nlohmann::json row = nlohmann::json::parse(line, nullptr, false);
        if (row.is_discarded() || !IsFlightRow(row)) return;  // not a row: the flight is reported missing
        reported[job].insert(row["scenario"].get<std::string>());
        emit(row);
      });
  for (std::size_t job = 0; job < seeds.size(); ++job) {
    const ChildOutcome& outcome = outcomes[job];
    const std::string why = !outcome.error.empty() ? outcome.error : fmt::format("exited {}", outcome.exit_code);
    for (sim::Scenario scenario : scenarios) {
      if (reported[job].count(sim::ScenarioName(scenario)) == 0) {
        emit(MissingRow(seeds[job], scenario,
                        "the flight's process did not report it (" + why + "; see " + jobs[job].log_path + ")"));
      }
    }
  }
}

void PrintBatchTable(const nlohmann::json& rows) {
  std::cout << fmt::format("{:>6} {:<13} {:>14} {:>7} {:>11} {:>10} {:>9} {:>8} {:>10} {:>6}\n", "seed", "scenario",
                           "completed", "end_m", "xtrack_mean", "xtrack_max", "alt_rms", "yaw_rms", "recovery_s",
                           "fps");
  for (const nlohmann::json& row : rows) {
    const bool completed = row.value("completed", false);
    const bool false_finish = row.value("false_finish", false);
    const bool shortcut = row.value("shortcut", false);
    std::cout << fmt::format("{:>6} {:<13} {:>14} {:>7.2f} {:>11.2f} {:>10.2f} {:>9.2f} {:>8.1f} {:>10.1f} {:>6.1f}\n",
                             row.value("seed", std::uint64_t{0}), row.value("scenario", std::string("?")),
                             completed      ? "yes"
                             : false_finish ? "NO (false fin)"
                             : shortcut     ? "NO (shortcut)"
                                            : "NO",
                             row.value("end_error_m", 0.0), row.value("cross_track_mean_m", 0.0),
                             row.value("cross_track_max_m", 0.0), row.value("altitude_rms_m", 0.0),
                             row.value("yaw_rms_deg", 0.0), row.value("recovery_s", 0.0), row.value("fps", 0.0));
  }
}

// N seeds x the scenarios: one teach per seed (each seed is its own world),
// then every scenario's repeat; a row per flight, streamed with --jsonl,
// and OUT/index.html over all of them.
int Batch(const SimArgs& args) {
  std::vector<std::uint64_t> seeds;
  std::vector<sim::Scenario> scenarios;
  Status status = ParseBatch(args, &seeds, &scenarios);
  if (!status.ok()) return Fail(status);
  sim::SimOptions options;
  status = Options(args, &options);
  if (!status.ok()) return Fail(status);
  nlohmann::json rows = nlohmann::json::array();
  auto emit = [&](nlohmann::json row) {
    if (args.jsonl) std::cout << row.dump() << std::endl;  // flushed: a parent reads it as it comes
    rows.push_back(std::move(row));
  };
  if (args.jobs > 1 && seeds.size() > 1) {
    std::cerr << fmt::format("sim batch: {} seeds x {} scenarios, {} at once (logs in {}/seed-N/batch.log)\n",
                             seeds.size(), scenarios.size(), std::min<std::size_t>(args.jobs, seeds.size()), args.out);
    FlySeedsInParallel(args, seeds, scenarios, emit);
  } else {
    for (std::uint64_t seed : seeds) FlySeed(args, options, seed, scenarios, emit);
  }
  if (args.json) std::cout << rows.dump() << "\n";
  if (!args.json && !args.jsonl) PrintBatchTable(rows);
  int completed = 0;
  for (const nlohmann::json& row : rows) completed += row.value("completed", false) ? 1 : 0;
  // A child's batch (--jsonl --jobs 1) leaves the report to its parent.
  if (!(args.jsonl && args.jobs == 1 && seeds.size() == 1)) {
    status = WriteBatchReport(args.out, rows);
    if (!status.ok()) return Fail(status);
    std::cerr << fmt::format("sim batch: report {}/index.html\n", args.out);
  }
  std::cerr << fmt::format("sim batch: {} of {} flights completed\n", completed, rows.size());
  return completed == static_cast<int>(rows.size()) ? kExitOk : Fail("some simulated flights did not complete");
}

void CommonOptions(CLI::App* cmd, SimArgs* args) {
  cmd->add_option("--world", args->world_file,
                  "World JSON file (seed, rocks, trees, landscape, route waypoints or route_from_seed)");
  cmd->add_option("--out", args->out, "Folder for the route, ground truth and reports")->capture_default_str();
  cmd->add_option("--min-match-fraction", args->min_match_fraction,
                  "Teach: a new keyframe when fewer of the last keyframe's features match (20 Hz frames "
                  "change little, so the simulator keys more densely than a hand-held walk)")
      ->capture_default_str();
  cmd->add_option("--max-height-change", args->max_height_change_m,
                  "Teach: also a new keyframe where the altimeter has moved this far from the last keyframe's "
                  "height (m; 0 = off: docs/simulator.md)")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  cmd->add_option("--eta1", args->eta1, "Repeat: trust in vision against the magnetometer (Eq. 14)")
      ->check(FiniteIn(0, 1))
      ->capture_default_str();
  cmd->add_option("--cruise-speed", args->cruise_speed_mps,
                  "Repeat: forward speed where well matched (m/s; default the teach pilot's)")
      ->check(FiniteIn(0.1, 10))
      ->capture_default_str();
  cmd->add_flag("!--no-ground-speed", args->ground_speed,
                "Repeat: the vehicle has no ground-speed estimate (no optical flow): the route's end is judged by "
                "the views alone, and nothing holds the set-point against the wind");
  cmd->add_flag("!--no-ground-loop", args->ground_loop,
                "Repeat: command the vehicle through the air, as the engine's speeds are, without holding them over "
                "the ground (the wind then carries it off)");
  cmd->add_option("--ground-loop-proportional", args->ground_loop_proportional,
                  "Repeat: m/s of correction per m/s of ground-velocity error (GroundVelocityLoopOptions)")
      ->check(FiniteIn(0, 10))
      ->capture_default_str();
  cmd->add_option("--ground-loop-integral", args->ground_loop_integral,
                  "Repeat: the ground velocity loop's integral gain, 1/s: how fast it learns the wind")
      ->check(FiniteIn(0, 20))
      ->capture_default_str();
  cmd->add_option("--ground-loop-drift", args->ground_loop_drift,
                  "Repeat: take back the sideways drift the ground velocity loop measured at this rate, 1/s "
                  "(0 = leave it to the views)")
      ->check(FiniteIn(0, 10))
      ->capture_default_str();
  cmd->add_flag("!--no-heading-cue", args->heading_cue,
                "Repeat: steer by features and sensors alone, never by the whole-image heading cue (the "
                "teach still stores it)");
  cmd->add_flag("!--no-lateral", args->lateral,
                "Repeat: steer by yaw alone, never strafing back to the taught path where the end keyframe's "
                "matches show an offset (docs/simulator.md)");
  AddEnumOption(cmd, "--lateral-cue", &args->lateral_cue, {LateralCue::kGroundPlane, LateralCue::kEpipole},
                LateralCueName,
                "Repeat: read the sideways offset from the epipole, the direction to the keyframe's place, or from "
                "the ground points' rows (metres; docs/simulator.md)");
  cmd->add_flag("--height-evidence", args->height_evidence,
                "Repeat: weigh the altimeter against the window's taught heights where they differ (sigma 0.5 m; "
                "off by default: docs/simulator.md)");
  cmd->add_option("--backtrack-margin", args->backtrack_margin,
                  "Repeat: a frame counts towards a step back only when the earlier segment's score leads by more "
                  "than this fraction (0 = any lead: docs/simulator.md)")
      ->check(FiniteIn(0, 10))
      ->capture_default_str();
  cmd->add_option("--turn-overdue-after", args->turn_overdue_after,
                  "Repeat: in a turn taught on the spot, stop creeping forward and turn in place after this many "
                  "times the segment's taught duration (0 = never: docs/simulator.md)")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  cmd->add_option("--approach-overdue-after", args->approach_overdue_after,
                  "Repeat: count a keyframe before a turn on the spot reached once the vehicle has flown towards it "
                  "this many times as far as the teacher could have (0 = never: docs/simulator.md)")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  cmd->add_option("--before-turn-size-gate", args->before_turn_size_gate,
                  "Repeat: before a turn on the spot, let the size ratio say a keyframe is reached only where the "
                  "matches' expansion is at least this (-1 = always: docs/simulator.md)")
      ->check(FiniteIn(-1, 0.1))
      ->capture_default_str();
  cmd->add_option("--final-expansion", args->final_expansion,
                  "Repeat: the route's last keyframe is reached once the matches' expansion has come up to this "
                  "(a fraction of the width) for two frames (docs/simulator.md)")
      ->check(FiniteIn(-0.099, 0.099))
      ->capture_default_str();
  cmd->add_option("--final-after-flown", args->final_after_flown,
                  "Repeat: the route's last keyframe is reached only once the vehicle has flown this fraction of "
                  "the taught distance from the last turn or climb on the spot (0 = off; docs/simulator.md)")
      ->check(FiniteIn(0, 2))
      ->capture_default_str();
  cmd->add_option("--climb-height-within", args->climb_height_within,
                  "Repeat: a segment taught climbing or descending on the spot (by its rate and its keyframes' "
                  "views) is hovered and its end keyframe reached once the altimeter is within this many metres "
                  "of its taught height (0 = off: crept through, judged by the views; docs/simulator.md)")
      ->check(FiniteIn(0, 10))
      ->capture_default_str();
  cmd->add_option("--distance-factor", args->distance_factor,
                  "Repeat: keep a match whose Hamming distance is at most this times the mean over all candidates "
                  "(Algorithm 1 line 3; paper: 0.5)")
      ->check(FiniteIn(0.01, 10))
      ->capture_default_str();
  AddEnumOption(cmd, "--exposure-region", &args->exposure_region,
                {ExposureRegion::kGround, ExposureRegion::kWholeFrame}, ExposureRegionName,
                "Repeat: bring each frame's brightness to its keyframe's over the lower half, where the camera sees "
                "the ground (routes taught before schema 5 fall back to the whole frame), or over the whole frame "
                "(docs/simulator.md)");
  cmd->add_option("--equalize-below", args->equalize_below,
                  "Repeat: a frame with fewer features than this fraction of its keyframe's is extracted again "
                  "from the frame locally equalized (CLAHE; 0 = never: docs/simulator.md)")
      ->check(FiniteIn(0, 10))
      ->capture_default_str();
  const LooseSteeringOptions loose;
  cmd->add_flag("--loose-steering", args->loose_steering,
                fmt::format("Repeat: on fewer than {} steering matches, steer by the end keyframe's matches through a "
                            "distance stage at {} x the mean where those are more (off by default: docs/simulator.md)",
                            loose.below_matches, loose.distance_factor));
  cmd->add_flag("!--no-expansion-before-turns", args->expansion_before_turns,
                "Repeat: judge a keyframe before a turn taught on the spot by the size ratio alone, not also by "
                "whether its near features have spread out to where it saw them (docs/simulator.md)");
  cmd->add_flag("--height-veto", args->height_veto,
                "Repeat: refuse a step back to an earlier segment while the altimeter fits the current segment's "
                "taught heights and not the earlier one's (off by default: docs/simulator.md)");
  AddSteeringOption(cmd, &args->steering);
  cmd->add_flag("--sensor-bias", args->sensor_bias,
                "Repeat: learn the compass's offset from the funnel lane and read psi_0 on it (off by default: "
                "docs/simulator.md)");
  cmd->add_option("--cue-check-below-matches", args->cue_check_below_matches,
                  "Repeat: tracking on fewer matches than this, the heading cue checks the funnel lane (0 = "
                  "only while lost)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  cmd->add_option("--camera-width", args->camera_width, "Camera width (px)")
      ->check(CLI::Range(64, 4096))
      ->capture_default_str();
  cmd->add_option("--camera-height", args->camera_height, "Camera height (px)")
      ->check(CLI::Range(48, 4096))
      ->capture_default_str();
  cmd->add_option("--diagonal-fov", args->diagonal_fov_deg, "Camera's diagonal field of view (degrees)")
      ->check(FiniteIn(10, 170))
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print JSON with the metrics");
}

}  // namespace

void AddSimCommand(CLI::App& app, int* exit_code) {
  CLI::App* sim = app.add_subcommand("sim", "Closed-loop simulator: teach and repeat a route headless (EGL)");
  sim->require_subcommand(1);
  auto args = std::make_shared<SimArgs>();
  auto load = [args](sim::SimOptions* options) { return Options(*args, options); };

  auto seed_option = [args](CLI::App* cmd) {
    cmd->add_option("--seed", args->seed,
                    "World seed: its scenery, landscape and the route it draws (as a batch's seed; default: the "
                    "built-in demo world)");
  };
  CLI::App* teach = sim->add_subcommand("teach", "A scripted pilot flies the world's route and records it");
  CommonOptions(teach, args.get());
  seed_option(teach);
  teach->add_option("--route", args->route, "Route file (default OUT/route.db)");
  teach->callback([args, exit_code, load] {
    sim::SimOptions options;
    std::vector<sim::Sample> taught;
    Status status = load(&options);
    if (status.ok()) status = Teach(options, args->out, RoutePath(*args), &taught);
    *exit_code = status.ok() ? kExitOk : Fail(status);
  });

  CLI::App* repeat = sim->add_subcommand("repeat", "Fly a taught route with the repeat engine in the loop");
  CommonOptions(repeat, args.get());
  seed_option(repeat);
  repeat->add_option("--route", args->route, "Route file (default OUT/route.db)");
  repeat->add_option("--scenario", args->scenario, "One of: " + sim::ScenarioNames())
      ->check([](const std::string& name) {
        sim::Scenario scenario;
        return sim::ParseScenario(name, &scenario) ? std::string()
                                                   : "unknown scenario; one of: " + sim::ScenarioNames();
      })
      ->capture_default_str();
  repeat->callback([args, exit_code, load] {
    sim::SimOptions options;
    std::vector<sim::Sample> taught;
    sim::Scenario scenario = sim::Scenario::kNominal;
    sim::ParseScenario(args->scenario, &scenario);
    sim::RepeatRun run;
    Status status = load(&options);
    if (status.ok()) status = ReadTruth((fs::path(args->out) / "teach_truth.csv").string(), &taught);
    if (status.ok()) status = Repeat(options, args->out, RoutePath(*args), taught, scenario, &run);
    *exit_code = status.ok() ? PrintRepeat(*args, run) : Fail(status);
  });

  CLI::App* demo = sim->add_subcommand("demo", "Teach, then a nominal repeat, then the report");
  CommonOptions(demo, args.get());
  seed_option(demo);
  demo->callback([args, exit_code, load] {
    sim::SimOptions options;
    std::vector<sim::Sample> taught;
    sim::RepeatRun run;
    Status status = load(&options);
    if (status.ok()) status = Teach(options, args->out, RoutePath(*args), &taught);
    if (status.ok()) status = Repeat(options, args->out, RoutePath(*args), taught, sim::Scenario::kNominal, &run);
    *exit_code = status.ok() ? PrintRepeat(*args, run) : Fail(status);
  });

  CLI::App* vehicle = sim->add_subcommand(
      "vehicle", "Teach, then be a PX4-like MAVLink vehicle with an H.264/RTP camera for `retrace fly` to repeat");
  CommonOptions(vehicle, args.get());
  seed_option(vehicle);
  vehicle->add_option("--route", args->route, "Route file (default OUT/route.db)");
  auto vehicle_args = std::make_shared<SimVehicleArgs>();
  AddSimVehicleOptions(vehicle, vehicle_args.get());
  vehicle->callback([args, vehicle_args, exit_code, load] {
    sim::SimOptions options;
    std::vector<sim::Sample> taught;
    Status status = load(&options);
    if (status.ok()) status = Teach(options, args->out, RoutePath(*args), &taught);
    *exit_code = status.ok() ? RunSimVehicle(*vehicle_args, options, args->out, RoutePath(*args), taught, args->json)
                             : Fail(status);
  });

  CLI::App* batch = sim->add_subcommand(
      "batch", "N seeds x scenarios: teach each seed's world, repeat every scenario, print a summary table");
  CommonOptions(batch, args.get());
  batch->add_option("--seeds", args->seeds, "World seeds, comma-separated")->capture_default_str();
  batch->add_option("--scenarios", args->scenarios, "all, or a comma-separated list of scenarios")
      ->capture_default_str();
  batch->add_option("--jobs", args->jobs, "Seeds flown at once, one process each (default: one per core)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  batch->add_flag("--jsonl", args->jsonl, "Print a JSON line per flight as it finishes");
  batch->add_flag("--demo-route", args->demo_route,
                  "Fly the built-in route in every seed's world instead of the route each seed draws");
  batch->add_flag("--reuse-teach", args->reuse_teach,
                  "Repeat on the route a seed's folder already holds when this binary taught it with these teach "
                  "options (its teach.json), instead of teaching again: for comparing repeat options");
  batch->callback([args, exit_code] { *exit_code = Batch(*args); });
}

}  // namespace retrace::cli

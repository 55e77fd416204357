#include "apps/retrace/sim_report.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "apps/retrace/plots.h"
#include "retrace/core/statistics.h"

namespace retrace::cli {

namespace fs = std::filesystem;

Status WriteTruth(const std::string& path, const std::vector<sim::Sample>& samples) {
  std::ofstream out(path);
  if (!out) return Status::IoError("cannot write " + path);
  out << "time_s,x,y,z,heading_deg,segment,state\n";
  for (const sim::Sample& s : samples) {
    // Shortest round-trip form: a repeat restarted from the file (sim
    // repeat, sim batch --reuse-teach) starts and is scored exactly as one
    // flown from the teach in memory.
    out << fmt::format("{},{},{},{},{},{},{}\n", s.time_s, s.position.x, s.position.y, s.position.z, s.heading_deg,
                       s.segment, s.state);
  }
  return Status::Ok();
}

Status WriteSteps(const std::string& path, const sim::RepeatRun& run) {
  std::ofstream out(path);
  if (!out) return Status::IoError("cannot write " + path);
  out << "time_s,segment,state,end_matches,steering_matches,size_ratio,expansion,desired_heading_deg,desired_height_m,"
         "forward_mps,heading_source,cue_deg,cue_confident,cross_track_m,signed_offset_m,lateral_estimate_m,"
         "lateral_ratio,lateral_mps,heading_bias_deg,height_bias_m,lateral_refusal,climb_hover,fix_keyframe,flown_s,"
         "taught_to_end_s,ground_forward_mps,ground_lateral_mps,wind_east_mps,wind_north_mps,"
         "ground_drift_m,exposure_gain,equalized,lost_s,hovering_lost\n";
  for (std::size_t i = 0; i < run.steps.size() && i < run.path.size(); ++i) {
    const sim::StepTrace& t = run.steps[i];
    out << fmt::format(
        "{:.3f},{},{},{},{},{:.4f},{:.5f},{:.2f},{:.3f},{:.3f},{},{},{},{:.3f},{:.3f},{},{},{:.3f},"
        "{:.2f},{:.3f},{},{},{},{:.2f},{:.2f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{},{:.2f},{}\n",
        run.path[i].time_s, run.path[i].segment, run.path[i].state, t.end_matches, t.steering_matches, t.size_ratio,
        t.expansion, t.desired_heading_deg, t.desired_height_m, t.forward_speed_mps, t.heading_source,
        t.heading_cue_read ? fmt::format("{:.2f}", t.heading_cue_deg) : "", t.heading_cue_confident ? 1 : 0,
        i < run.cross_track_m.size() ? run.cross_track_m[i] : 0.0,
        i < run.signed_offset_m.size() ? run.signed_offset_m[i] : 0.0,
        t.lateral_offset_m ? fmt::format("{:.3f}", *t.lateral_offset_m) : "",
        t.lateral_offset_ratio ? fmt::format("{:.3f}", *t.lateral_offset_ratio) : "", t.lateral_speed_mps,
        t.heading_bias_deg, t.height_bias_m, t.lateral_refusal, t.hovering_climb ? 1 : 0, t.odometer_fix_keyframe,
        t.odometer_flown_s, t.odometer_taught_to_end_s, t.ground_velocity.forward_mps, t.ground_velocity.lateral_mps,
        t.ground_velocity.wind_east_mps, t.ground_velocity.wind_north_mps, t.ground_velocity.drift_m, t.exposure_gain,
        t.equalized ? 1 : 0, t.lost_for_s, t.hovering_lost ? 1 : 0);
  }
  return out ? Status::Ok() : Status::IoError("cannot write " + path);
}

Status ReadTruth(const std::string& path, std::vector<sim::Sample>* samples) {
  std::ifstream in(path);
  if (!in) return Status::NotFound("no taught ground truth at " + path + " (run `retrace sim teach` first)");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    sim::Sample s;
    double segment = 0;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &s.time_s, &s.position.x, &s.position.y, &s.position.z,
                    &s.heading_deg, &segment) != 6) {
      return Status::CorruptData(path + ": cannot read '" + line + "'");
    }
    s.segment = static_cast<int>(segment);
    samples->push_back(s);
  }
  if (samples->size() < 2) return Status::CorruptData(path + " holds no path");
  return Status::Ok();
}

nlohmann::json RepeatMetrics(const sim::RepeatRun& run) {
  return {{"scenario", sim::ScenarioName(run.scenario)},
          {"completed", run.completed},
          {"verdict", run.verdict.completed ? "completed" : run.verdict.why},
          {"finished", run.verdict.finished},
          {"false_finish", run.verdict.false_finish},
          {"left_corridor", run.verdict.left_corridor},
          {"shortcut", run.verdict.shortcut},
          {"skipped_m", run.verdict.skipped.length_m},
          {"end_error_m", run.verdict.end_error_m},
          {"end_height_error_m", run.verdict.end_height_error_m},
          {"time_outside_1m_s", run.time_outside_1m_s},
          {"abandoned", run.abandoned},
          {"gave_up", run.gave_up},
          {"hovering_lost_frames", run.hovering_lost_frames},
          {"time_s", run.time_s},
          {"frames", run.frames},
          {"control_rate_hz", run.control_rate_hz},
          {"step_ms", run.step_ms},
          {"cross_track_mean_m", run.cross_track_mean_m},
          {"cross_track_p95_m", run.cross_track_p95_m},
          {"cross_track_max_m", run.cross_track_max_m},
          {"altitude_rms_m", run.altitude_rms_m},
          {"yaw_error_mean_deg", run.yaw_error_mean_deg},
          {"yaw_rms_deg", run.yaw_rms_deg},
          {"recovery_s", run.recovery_s},
          {"render_fps", run.render_fps},
          {"unusable_frames", run.unusable_frames},
          {"image_cue_frames", run.image_cue_frames},
          {"first_unusable_reason", run.first_unusable_reason}};
}

namespace {

// The Fig. 20 strip: each snapshot with its matched features (yellow) and
// where they sat in the end keyframe (a line back to it), side by side.
Status WriteMatchStrip(const fs::path& path, const std::vector<sim::Snapshot>& snapshots) {
  if (snapshots.empty()) return Status::Ok();
  std::vector<cv::Mat> tiles;
  for (const sim::Snapshot& s : snapshots) {
    cv::Mat tile;
    cv::cvtColor(s.frame, tile, cv::COLOR_GRAY2BGR);
    for (std::size_t i = 0; i < s.matched_points.size() && i < s.keyframe_points.size(); ++i) {
      cv::line(tile, s.keyframe_points[i], s.matched_points[i], {255, 160, 0}, 1, cv::LINE_AA);
      cv::circle(tile, s.matched_points[i], 3, {0, 230, 255}, 1, cv::LINE_AA);
    }
    cv::putText(tile, fmt::format("t {:.1f} s  segment {}  {} matches", s.time_s, s.segment, s.matched_points.size()),
                {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {255, 255, 255}, 1, cv::LINE_AA);
    tiles.push_back(tile);
  }
  cv::Mat strip;
  cv::vconcat(tiles, strip);
  return WriteImage(path.string(), strip);
}

}  // namespace

Status WriteRepeatReport(const std::string& directory, const std::vector<sim::Sample>& taught,
                         const sim::RepeatRun& run) {
  const fs::path dir(directory);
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
  // What a shortcut went by, over the taught path: the corridor cannot show it.
  Series skipped_top{"gone by", {}, {}, SeriesColour(1)};
  for (std::size_t i = run.verdict.skipped.from_sample; i <= run.verdict.skipped.to_sample && i < taught.size(); ++i) {
    skipped_top.x.push_back(taught[i].position.x);
    skipped_top.y.push_back(taught[i].position.y);
  }
  std::vector<Series> top{taught_top, repeated_top};
  if (run.verdict.shortcut) top.push_back(skipped_top);
  Status status = WriteLinePlot((dir / "top_view.png").string(), top,
                                {"Top view: taught vs repeated path", "x east (m)", "y north (m)"}, 800, 700);
  if (status.ok()) {
    status = WriteLinePlot(
        (dir / "side_view.png").string(), {taught_side, repeated_side},
        {"Altitude along the route (repeat time scaled to teach time)", "teach time (s)", "altitude (m)"});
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
  if (status.ok()) {
    status = WriteBoxPlot((dir / "box_position.png").string(),
                          {{"cross-track", run.cross_track_m}, {"altitude", run.altitude_error_m}},
                          {"Position errors against the taught path", "", "error (m)"});
  }
  if (status.ok()) {
    status = WriteBoxPlot((dir / "box_yaw.png").string(), {{"yaw", run.yaw_error_deg}},
                          {"Yaw error against the taught path", "", "error (deg)"}, 360);
  }
  if (status.ok()) status = WriteMatchStrip(dir / "matches.png", run.snapshots);
  if (!status.ok()) return status;
  const nlohmann::json metrics = RepeatMetrics(run);
  std::ofstream html(dir / "index.html");
  html << "<!doctype html><html><head><meta charset='utf-8'><title>retrace simulated repeat</title>"
          "<style>body{font-family:sans-serif;margin:2em}td,th{padding:4px 10px;text-align:right}</style>"
          "</head><body><h1>retrace: simulated teach and repeat</h1>";
  // The verdict first, in colour: a false finish must not hide in a table.
  html << (run.completed ? "<p style='color:#1a7f37;font-size:1.4em'>Completed: stopped "
                         : "<p style='color:#cf222e;font-size:1.4em;font-weight:bold'>NOT completed: " +
                               run.verdict.why + ". Stopped ")
       << fmt::format("{:.2f} m from the taught end ({:+.2f} m in height); {:.1f} s more than 1 m off the path",
                      run.verdict.end_error_m, run.verdict.end_height_error_m, run.time_outside_1m_s)
       << "</p><table>";
  for (auto it = metrics.begin(); it != metrics.end(); ++it) {
    html << "<tr><th>" << it.key() << "</th><td>" << it.value().dump() << "</td></tr>";
  }
  html << "</table><p><img src='top_view.png'></p><p><img src='side_view.png'></p>"
          "<p><img src='errors.png'></p><p><img src='box_position.png'> <img src='box_yaw.png'></p>"
          "<h2>Matched features (Fig. 20)</h2><p><img src='matches.png'></p>"
          "<p>Data: repeat_truth.csv, teach_truth.csv</p></body></html>\n";
  return html ? Status::Ok() : Status::IoError("cannot write " + (dir / "index.html").string());
}

namespace {

double Number(const nlohmann::json& row, const char* key) {
  return row.contains(key) && row[key].is_number() ? row[key].get<double>() : 0.0;
}

// Worst first: failures before completions, then by end error and the
// largest excursion.
std::vector<const nlohmann::json*> WorstFlights(const nlohmann::json& rows, std::size_t count) {
  std::vector<const nlohmann::json*> sorted;
  for (const nlohmann::json& row : rows) sorted.push_back(&row);
  std::sort(sorted.begin(), sorted.end(), [](const nlohmann::json* a, const nlohmann::json* b) {
    const bool fa = !(*a)["completed"].get<bool>(), fb = !(*b)["completed"].get<bool>();
    if (fa != fb) return fa;
    return Number(*a, "end_error_m") + Number(*a, "cross_track_max_m") >
           Number(*b, "end_error_m") + Number(*b, "cross_track_max_m");
  });
  if (sorted.size() > count) sorted.resize(count);
  return sorted;
}

}  // namespace

Status WriteBatchReport(const std::string& out, const nlohmann::json& rows) {
  const fs::path dir(out);
  std::map<std::string, std::vector<const nlohmann::json*>> by_scenario;
  for (const nlohmann::json& row : rows) by_scenario[row["scenario"].get<std::string>()].push_back(&row);
  std::vector<BoxGroup> end_errors, cross_max;
  std::ostringstream table;
  table << "<table><tr><th>scenario</th><th>completed</th><th>false finishes</th><th>shortcuts</th>"
           "<th>end error median (m)</th><th>cross-track mean, median (m)</th><th>cross-track max, worst (m)</th></tr>";
  for (const auto& [scenario, flights] : by_scenario) {
    int completed = 0, false_finishes = 0, shortcuts = 0;
    std::vector<double> end, mean, max;
    for (const nlohmann::json* row : flights) {
      completed += (*row)["completed"].get<bool>() ? 1 : 0;
      false_finishes += row->value("false_finish", false) ? 1 : 0;
      shortcuts += row->value("shortcut", false) ? 1 : 0;
      end.push_back(Number(*row, "end_error_m"));
      mean.push_back(Number(*row, "cross_track_mean_m"));
      max.push_back(Number(*row, "cross_track_max_m"));
    }
    end_errors.push_back({scenario, end});
    cross_max.push_back({scenario, max});
    const bool all = completed == static_cast<int>(flights.size());
    table << fmt::format(
        "<tr><th>{}</th><td style='color:{}'>{} of {}</td><td style='color:{}'>{}</td><td style='color:{}'>{}</td>"
        "<td>{:.2f}</td><td>{:.2f}</td><td>{:.2f}</td></tr>",
        scenario, all ? "#1a7f37" : "#cf222e", completed, flights.size(), false_finishes > 0 ? "#cf222e" : "inherit",
        false_finishes, shortcuts > 0 ? "#cf222e" : "inherit", shortcuts, Median(end), Median(mean),
        *std::max_element(max.begin(), max.end()));
  }
  table << "</table>";
  Status status = WriteBoxPlot((dir / "box_end_error.png").string(), end_errors,
                               {"Where each flight stopped, per scenario", "", "end error (m)"}, 800);
  if (status.ok()) {
    status = WriteBoxPlot((dir / "box_cross_track_max.png").string(), cross_max,
                          {"Largest cross-track error, per scenario", "", "error (m)"}, 800);
  }
  if (!status.ok()) return status;
  std::ofstream html(dir / "index.html");
  html << "<!doctype html><html><head><meta charset='utf-8'><title>retrace simulated batch</title>"
          "<style>body{font-family:sans-serif;margin:2em}td,th{padding:4px 10px;text-align:right}"
          "figure{display:inline-block;margin:6px}</style></head><body><h1>retrace: simulated batch</h1>";
  int completed = 0;
  for (const nlohmann::json& row : rows) completed += row["completed"].get<bool>() ? 1 : 0;
  html << fmt::format(
              "<p style='font-size:1.3em;color:{}'>{} of {} flights completed (stopped within 1 m of the "
              "taught end, never 3 m off the path)</p>",
              completed == static_cast<int>(rows.size()) ? "#1a7f37" : "#cf222e", completed, rows.size())
       << table.str() << "<p><img src='box_end_error.png'> <img src='box_cross_track_max.png'></p>"
       << "<h2>The worst flights</h2>";
  for (const nlohmann::json* row : WorstFlights(rows, 6)) {
    const std::string seed = std::to_string((*row)["seed"].get<std::uint64_t>());
    const std::string scenario = (*row)["scenario"].get<std::string>();
    const std::string folder = "seed-" + seed + "/" + scenario;
    html << fmt::format(
        "<figure><a href='{0}/index.html'><img src='{0}/top_view.png' width='360'></a><figcaption>"
        "seed {1}, {2}: {3}</figcaption></figure>",
        folder, seed, scenario, row->value("verdict", std::string("?")));
  }
  html << "<p>Every flight's report: seed-N/SCENARIO/index.html</p></body></html>\n";
  return html ? Status::Ok() : Status::IoError("cannot write " + (dir / "index.html").string());
}

}  // namespace retrace::cli

#include "apps/retrace/repeat_csv.h"

#include <fmt/format.h>

#include "apps/retrace/cli_support.h"

namespace retrace::cli {

namespace {

std::string Optional(const std::optional<double>& value) {
  return value ? fmt::format("{:.3f}", *value) : std::string();
}

}  // namespace

// The flight's own columns after the paper's: the command that went out,
// the reach test's inputs, the route odometer, the sideways correction,
// the ground velocity loop and the exposure, so that a live flight's log
// shows what the simulator's repeat_steps.csv does. An empty lateral
// offset: none was read that frame (lateral_refusal says why).
Status RepeatCsv::Open(const std::string& path) {
  out_.open(path);
  if (!out_) return Status::IoError("cannot write " + path);
  out_ << "frame,image,state,segment,entropy,start_matches,end_matches,steering_matches,desired_heading_deg,"
          "desired_height_m,forward_speed_mps,visual_heading_correction_deg,visual_height_correction_m,"
          "heading_source,heading_cue_deg,heading_cue_score,"
          "command_forward_mps,command_lateral_mps,command_vertical_mps,command_yaw_rate_dps,size_ratio,expansion,"
          "fix_keyframe,flown_s,taught_to_end_s,lateral_offset_m,lateral_offset_ratio,lateral_mps,lateral_refusal,"
          "ground_loop_active,ground_forward_mps,ground_lateral_mps,wind_east_mps,wind_north_mps,ground_drift_m,"
          "exposure_gain,equalized,lost_s,hovering_lost,ms,error\n";
  return Status::Ok();
}

void RepeatCsv::Row(std::size_t frame, const std::string& image, const FrameResult& step) {
  const std::string message = step.status.ok() ? "" : step.status.message();
  const VelocityCommand& c = step.command;
  const GroundVelocityCorrection& g = step.ground_velocity;
  out_ << fmt::format("{},{},{},{},{:.4f},{},{},{},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},{},{:.3f},{:.3f},", frame,
                      CsvField(image), RepeatStateName(step.state), step.segment, step.entropy, step.start_matches,
                      step.end_matches, step.matched_points.size(), step.desired_heading_deg, step.desired_height_m,
                      step.forward_speed_mps, step.visual_heading_correction_deg, step.visual_height_correction_m,
                      step.heading_source, step.heading_cue_deg, step.heading_cue_score)
       << fmt::format("{:.3f},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},", c.forward_mps, c.lateral_mps, c.vertical_mps,
                      c.yaw_rate_dps, step.size_ratio, step.expansion)
       << fmt::format("{},{:.2f},{:.2f},{},{},{:.3f},{},", step.odometer_fix_keyframe, step.odometer_flown_s,
                      step.odometer_taught_to_end_s, Optional(step.lateral_offset_m),
                      Optional(step.lateral_offset_ratio), step.lateral_speed_mps, step.lateral_refusal)
       << fmt::format("{},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{},{:.2f},{},{:.2f},{}\n", g.active ? 1 : 0,
                      g.forward_mps, g.lateral_mps, g.wind_east_mps, g.wind_north_mps, g.drift_m, step.exposure_gain,
                      step.equalized ? 1 : 0, step.lost_for_s, step.hovering_lost ? 1 : 0, step.milliseconds,
                      CsvQuoted(message));
}

}  // namespace retrace::cli

#include "apps/retrace/repeat_csv.h"

#include <fmt/format.h>

#include "apps/retrace/cli_support.h"

namespace retrace::cli {

Status RepeatCsv::Open(const std::string& path) {
  out_.open(path);
  if (!out_) return Status::IoError("cannot write " + path);
  out_ << "frame,image,state,segment,entropy,start_matches,end_matches,steering_matches,desired_heading_deg,"
          "desired_height_m,forward_speed_mps,visual_heading_correction_deg,visual_height_correction_m,"
          "heading_source,heading_cue_deg,heading_cue_score,ms,error\n";
  return Status::Ok();
}

void RepeatCsv::Row(std::size_t frame, const std::string& image, const FrameResult& step) {
  const std::string message = step.status.ok() ? "" : step.status.message();
  out_ << fmt::format("{},{},{},{},{:.4f},{},{},{},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},{},{:.3f},{:.3f},{:.2f},{}\n",
                      frame, CsvField(image), RepeatStateName(step.state), step.segment, step.entropy,
                      step.start_matches, step.end_matches, step.matched_points.size(), step.desired_heading_deg,
                      step.desired_height_m, step.forward_speed_mps, step.visual_heading_correction_deg,
                      step.visual_height_correction_m, step.heading_source, step.heading_cue_deg,
                      step.heading_cue_score, step.milliseconds, CsvQuoted(message));
}

}  // namespace retrace::cli

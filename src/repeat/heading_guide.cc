#include "retrace/repeat/heading_guide.h"

#include <chrono>
#include <cmath>

namespace retrace {

Status HeadingGuideOptions::Check() const {
  if (Status status = cue.Check(); !status.ok()) return status.WithContext("heading guide");
  if (cue.ncc_weight > 0) {
    return Status::InvalidArgument("heading guide: cue.ncc_weight must be 0 (a stored cue carries no NCC term)");
  }
  if (!(min_score >= 0) || !std::isfinite(min_score)) {
    return Status::InvalidArgument("heading guide: min_score must be a number >= 0");
  }
  if (check_below_matches < 0) return Status::InvalidArgument("heading guide: check_below_matches must be >= 0");
  if (!(max_disagreement_deg >= 0 && max_disagreement_deg <= 180)) {
    return Status::InvalidArgument("heading guide: max_disagreement_deg must be in [0, 180]");
  }
  return Status::Ok();
}

void HeadingGuide::SetFrame(const cv::Mat& frame) {
  frame_ = frame;
  frame_made_ = false;
}

void HeadingGuide::SetFrame(const cv::Mat& frame, const ImageCue& cue, const Status& cue_status) {
  frame_ = frame;
  frame_cue_ = cue;
  frame_status_ = cue_status;
  frame_made_ = true;
}

HeadingCueReading HeadingGuide::Read(const RouteHeadingCues& cues, int keyframe, double deg_per_px) {
  const auto start = std::chrono::steady_clock::now();
  HeadingCueReading reading = Compare(cues, keyframe, deg_per_px);
  reading.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return reading;
}

HeadingCueReading HeadingGuide::Compare(const RouteHeadingCues& cues, int keyframe, double deg_per_px) {
  HeadingCueReading reading;
  reading.keyframe = keyframe;
  if (!options_.enabled) {
    reading.status = Status::FailedPrecondition("the heading cue is off");
    return reading;
  }
  const ImageCue* stored = nullptr;
  reading.status = cues.Get(keyframe, options_.cue, &stored);
  if (!reading.status.ok()) return reading;
  if (!frame_made_) {
    frame_status_ = MakeImageCue(frame_, options_.cue, &frame_cue_, &scratch_);
    frame_made_ = true;
  }
  reading.status = frame_status_;
  if (!reading.status.ok()) return reading;
  ShiftCurve curve;
  reading.status = CompareImageCues(*stored, frame_cue_, options_.cue, &curve);
  if (!reading.status.ok()) return reading;
  // dx = x_frame - x_keyframe: the scene sits further right in the frame
  // than in the keyframe when the vehicle is turned left of it, so a
  // positive shift asks to turn right (the funnel lane's sign, Eq. 13).
  const double dx = curve.Peak();
  reading.score = curve.At(dx);
  reading.correction_deg = dx * deg_per_px;
  reading.confident = std::isfinite(dx) && reading.score >= options_.min_score;
  return reading;
}

}  // namespace retrace

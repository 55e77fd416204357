#pragma once

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/heading/heading_cue.h"
#include "retrace/route/route_loader.h"

namespace retrace {

// Heading registration in flight: the whole-image cue (heading/) between
// the live frame and a keyframe's stored cue says how far the view is
// turned from the keyframe's, where the funnel lane has too little to go
// on. The seed paper flies the taught heading blind when features fail
// (psi_0 alone, Eq. 14); the cue keeps the view's own evidence in the loop.
struct HeadingGuideOptions {
  bool enabled = true;
  // The cue; its layout must be the one the route's cues were made with
  // (TeachOptions::heading_cue), else they are refused as unusable.
  ImageShiftOptions cue;
  // A peak correlation below this is no evidence. On stromovka the best
  // peak of a winter frame against another place's summer keyframe never
  // passed 0.26 (101 frames), while the right place across the seasons
  // peaked at 0.25 in the median: 0.3 trusts the cue only where it cannot
  // be another place (docs/teach_repeat.md).
  double min_score = 0.3;
  // While tracking on fewer matches than this the cue checks the funnel
  // lane; with more, the features' own evidence is left alone (and the
  // 0.5-0.8 ms per comparison is not spent).
  int check_below_matches = 40;
  // ... and replaces the funnel lane's correction when the two disagree by
  // more than this.
  double max_disagreement_deg = 10;
  // The live frame's own cue (0.8 ms at 640x480) is made on a second thread
  // while its features are extracted, when a step is likely to read it
  // (RepeatEngine::expects_heading_cue). Off for a single-core computer,
  // where the thread would only compete with the extraction.
  bool frame_cue_in_parallel = true;
  Status Check() const;
};

// What the cue said about one frame against one keyframe.
struct HeadingCueReading {
  Status status;           // why there is no reading (no cue stored, damaged, ...)
  bool confident = false;  // status OK and score >= min_score
  int keyframe = -1;
  double correction_deg = 0;  // the turn that aligns the view with the keyframe's; + = right
  double score = 0;           // the curve's peak
  // This reading's cost: fetching and decoding the stored cue (when not
  // cached), the frame's own cue (on the frame's first reading) and the
  // comparison.
  double milliseconds = 0;
};

// Not thread-safe; one per repeat.
class HeadingGuide {
 public:
  explicit HeadingGuide(HeadingGuideOptions options = {}) : options_(options) {}
  const HeadingGuideOptions& options() const { return options_; }
  // The frame the next readings are about (kept by reference until the
  // next call); its own cue is made once, on the first reading.
  void SetFrame(const cv::Mat& frame);
  // The same with the frame's cue made already (RepeatFramePreparer), or
  // why it could not be made.
  void SetFrame(const cv::Mat& frame, const ImageCue& cue, const Status& cue_status);
  // `deg_per_px`: gamma_1 (FunnelLaneController::Gamma1), the horizontal
  // angle of one pixel.
  HeadingCueReading Read(const RouteHeadingCues& cues, int keyframe, double deg_per_px);

 private:
  HeadingCueReading Compare(const RouteHeadingCues& cues, int keyframe, double deg_per_px);
  HeadingGuideOptions options_;
  cv::Mat frame_;  // a header sharing the caller's pixels
  ImageCue frame_cue_;
  ImageCueScratch scratch_;  // kept from frame to frame
  Status frame_status_;
  bool frame_made_ = false;
};

}  // namespace retrace

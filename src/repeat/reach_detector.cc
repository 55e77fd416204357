#include "retrace/repeat/reach_detector.h"

#include <algorithm>
#include <cmath>

#include "retrace/core/statistics.h"

namespace retrace {

Status ReachOptions::Check() const {
  if (!(size_ratio > 0) || frames < 1) {
    return Status::InvalidArgument("reach: size_ratio must be > 0 and frames >= 1");
  }
  if (min_matches < 1) return Status::InvalidArgument("reach: min_matches must be >= 1");
  if (!(final_expansion > -0.1 && final_expansion < 0.1) ||
      !(before_turn_expansion > -0.1 && before_turn_expansion < 0.1)) {
    return Status::InvalidArgument(
        "reach: final_expansion and before_turn_expansion must be in (-0.1, 0.1) of the width");
  }
  if (!(final_past_expansion >= final_expansion && final_past_expansion < 0.1)) {
    return Status::InvalidArgument("reach: final_past_expansion must be in [final_expansion, 0.1) of the width");
  }
  if (!(before_turn_size_gate >= -1 && before_turn_size_gate < 0.1)) {
    return Status::InvalidArgument("reach: before_turn_size_gate must be in [-1, 0.1) of the width (-1 = no gate)");
  }
  if (!(approach_overdue_after >= 0) || !std::isfinite(approach_overdue_after)) {
    return Status::InvalidArgument("reach: approach_overdue_after must be a finite number >= 0 (0 = off)");
  }
  if (!(final_after_flown >= 0 && final_after_flown <= 2)) {
    return Status::InvalidArgument("reach: final_after_flown must be in [0, 2] of the taught distance (0 = off)");
  }
  return Status::Ok();
}

double SignedExpansion(const FeatureSet& current, const FeatureSet& keyframe,
                       const std::vector<FilteredMatch>& matches) {
  if (matches.empty() || current.image_width <= 0) return 0;
  std::vector<double> dx, dy;
  for (const FilteredMatch& m : matches) {
    dx.push_back(current.keypoints[m.current].x - keyframe.keypoints[m.reference].x);
    dy.push_back(current.keypoints[m.current].y - keyframe.keypoints[m.reference].y);
  }
  const double mdx = Median(dx), mdy = Median(dy);
  const double cx = current.image_width / 2.0, cy = current.image_height / 2.0;
  const double dead = 0.1 * current.image_width;
  double sum = 0;
  int count = 0;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const Keypoint& k = keyframe.keypoints[matches[i].reference];
    if (std::abs(k.x - cx) > dead) {
      sum += (dx[i] - mdx) * (k.x > cx ? 1 : -1);
      ++count;
    }
    if (std::abs(k.y - cy) > dead) {
      sum += (dy[i] - mdy) * (k.y > cy ? 1 : -1);
      ++count;
    }
  }
  return count > 0 ? sum / count / current.image_width : 0;
}

void ReachDetector::Reset() { frames_ = 0; }

double MeanSizeRatio(const FeatureSet& current, const FeatureSet& keyframe, const std::vector<FilteredMatch>& matches) {
  double sum = 0;
  int count = 0;
  for (const FilteredMatch& m : matches) {
    const double reference = keyframe.keypoints[m.reference].size;
    if (reference > 0) {
      sum += current.keypoints[m.current].size / reference;
      ++count;
    }
  }
  return count > 0 ? sum / count : 0;
}

bool ReachDetector::Update(double size_ratio, int matches) {
  return CountInARow(matches >= options_.min_matches && size_ratio >= options_.size_ratio);
}

bool ReachDetector::UpdateFinal(double size_ratio, int matches, double expansion, const RouteOdometerReading& flown) {
  const bool at_it = size_ratio >= options_.size_ratio && expansion >= options_.final_expansion;
  const bool past_it = expansion >= options_.final_past_expansion;
  return CountInARow(matches >= options_.min_matches && (at_it || past_it) && FlownFarEnough(flown));
}

bool ReachDetector::FlownFarEnough(const RouteOdometerReading& flown) const {
  return flown.fix_keyframe < 0 || !(options_.final_after_flown > 0) ||
         flown.flown_s >= options_.final_after_flown * flown.taught_to_end_s;
}

bool ReachDetector::UpdateBeforeTurn(double size_ratio, int matches, double expansion, bool taught_forward) {
  const bool grown =
      size_ratio >= options_.size_ratio && (!taught_forward || expansion >= options_.before_turn_size_gate);
  return CountInARow(matches >= options_.min_matches && (grown || expansion >= options_.before_turn_expansion));
}

bool ReachDetector::ApproachOverdue(double flown_taught_seconds, double taught_seconds) const {
  return options_.approach_overdue_after > 0 && taught_seconds > 0 && std::isfinite(taught_seconds) &&
         flown_taught_seconds > options_.approach_overdue_after * taught_seconds;
}

bool ReachDetector::CountInARow(bool reached_this_frame) {
  frames_ = reached_this_frame ? frames_ + 1 : 0;
  if (frames_ < options_.frames) return false;
  Reset();
  return true;
}

}  // namespace retrace

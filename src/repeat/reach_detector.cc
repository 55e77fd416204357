#include "retrace/repeat/reach_detector.h"

namespace retrace {

Status ReachOptions::Check() const {
  if (!(size_ratio > 0) || frames < 1) {
    return Status::InvalidArgument("reach: size_ratio must be > 0 and frames >= 1");
  }
  if (min_matches < 1) return Status::InvalidArgument("reach: min_matches must be >= 1");
  return Status::Ok();
}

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
  const bool reached = size_ratio >= options_.size_ratio && matches >= options_.min_matches;
  frames_ = reached ? frames_ + 1 : 0;
  if (frames_ < options_.frames) return false;
  frames_ = 0;
  return true;
}

}  // namespace retrace

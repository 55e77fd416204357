#include "retrace/repeat/reach_detector.h"

#include <algorithm>
#include <cmath>

namespace retrace {

Status ReachOptions::Check() const {
  if (!(size_ratio > 0) || frames < 1) {
    return Status::InvalidArgument("reach: size_ratio must be > 0 and frames >= 1");
  }
  if (min_matches < 1) return Status::InvalidArgument("reach: min_matches must be >= 1");
  if (!(final_parallax > 0 && final_parallax < 0.1) || !(final_passed_margin > 0 && final_passed_margin < 0.1)) {
    return Status::InvalidArgument("reach: final_parallax and final_passed_margin must be in (0, 0.1) of the width");
  }
  return Status::Ok();
}

double ParallaxSpread(const FeatureSet& current, const FeatureSet& keyframe, const std::vector<FilteredMatch>& matches) {
  if (matches.empty()) return 0;
  std::vector<double> dx;
  dx.reserve(matches.size());
  for (const FilteredMatch& m : matches) dx.push_back(current.keypoints[m.current].x - keyframe.keypoints[m.reference].x);
  const auto middle = dx.begin() + static_cast<std::ptrdiff_t>(dx.size() / 2);
  std::nth_element(dx.begin(), middle, dx.end());
  const double shift = *middle;
  for (double& v : dx) v = std::abs(v - shift);
  const auto at = dx.begin() + static_cast<std::ptrdiff_t>(8 * (dx.size() - 1) / 10);
  std::nth_element(dx.begin(), at, dx.end());
  return *at;
}

void ReachDetector::Reset() {
  frames_ = 0;
  least_parallax_ = 1e9;
  rising_frames_ = 0;
}

bool ReachDetector::UpdateFinal(double size_ratio, int matches, double parallax) {
  const bool judged = size_ratio >= options_.size_ratio && matches >= options_.min_matches;
  if (!judged) {
    frames_ = rising_frames_ = 0;
    return false;
  }
  least_parallax_ = std::min(least_parallax_, parallax);
  frames_ = parallax <= options_.final_parallax ? frames_ + 1 : 0;
  const bool passed = least_parallax_ <= 2 * options_.final_parallax &&
                      parallax >= least_parallax_ + options_.final_passed_margin;
  rising_frames_ = passed ? rising_frames_ + 1 : 0;
  if (frames_ < options_.frames && rising_frames_ < options_.frames + 1) return false;
  Reset();
  return true;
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

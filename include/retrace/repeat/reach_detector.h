#pragma once

#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/match_filter.h"

namespace retrace {

// A keyframe is reached when the mean size ratio of the matched features
// (current / keyframe) reaches size_ratio for `frames` frames in a row:
// features grow as the vehicle approaches and equal the keyframe's at its
// position (the seed paper's Algorithm 2 reasoning).
struct ReachOptions {
  double size_ratio = 0.97;
  int frames = 2;
  // ... judged only on at least this many matches: on a handful the mean
  // ratio is noise, and under changed light (few matches) a reach every
  // other frame once carried the estimate 36 segments ahead in 2 s.
  int min_matches = 15;
  // Within the route, reaching a segment's end keyframe this way also
  // advances to the next segment (localization alone lags where the route
  // turns on the spot, since the next keyframes look elsewhere).
  bool advance_on_reach = true;
  Status Check() const;
};

// Mean of current / keyframe size over the matches: < 1 while the vehicle
// is still before the keyframe, 1 at it. The mean, not the median: sizes
// come in coarse steps, and the median of step-rounded ratios sits at 1
// long before the keyframe. 0 without matches.
double MeanSizeRatio(const FeatureSet& current, const FeatureSet& keyframe, const std::vector<FilteredMatch>& matches);

class ReachDetector {
 public:
  explicit ReachDetector(ReachOptions options = {}) : options_(options) {}
  // One frame's evidence; true once the keyframe counts as reached (then
  // the count starts again).
  bool Update(double size_ratio, int matches);
  void Reset() { frames_ = 0; }
  const ReachOptions& options() const { return options_; }

 private:
  ReachOptions options_;
  int frames_ = 0;
};

}  // namespace retrace

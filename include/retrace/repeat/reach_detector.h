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
  // The route's last keyframe is where the vehicle stops, and the mean size
  // ratio cannot place it: in a deep scene the distant features, whose size
  // barely changes, hold it near size_ratio metres before the keyframe
  // (docs/simulator.md, "An honest end"). What does place it is parallax:
  // the horizontal offsets of the matches from where they sat in the
  // keyframe, less their median (a heading error shifts them all alike),
  // shrink to their least at the keyframe. Its 80th percentile, as a
  // fraction of the image width, must fall to this...
  double final_parallax = 0.003;
  // ... or, should the vehicle pass the keyframe off to one side and never
  // see so little, the end counts as reached once the parallax has risen
  // this much above its least (which was within twice final_parallax)
  // for `frames` + 1 frames: the closest approach is behind it.
  double final_passed_margin = 0.0025;
  Status Check() const;
};

// The horizontal parallax spread of `matches` (see final_parallax), in
// pixels: the 80th percentile of |dx - median dx|, dx = current x minus
// keyframe x. 0 without matches.
double ParallaxSpread(const FeatureSet& current, const FeatureSet& keyframe, const std::vector<FilteredMatch>& matches);

// Mean of current / keyframe size over the matches: < 1 while the vehicle
// is still before the keyframe, 1 at it. The mean, not the median: sizes
// come in coarse steps, and the median of step-rounded ratios sits at 1
// long before the keyframe. 0 without matches.
double MeanSizeRatio(const FeatureSet& current, const FeatureSet& keyframe, const std::vector<FilteredMatch>& matches);

class ReachDetector {
 public:
  explicit ReachDetector(ReachOptions options = {}) : options_(options) {}
  // One frame's evidence; true once the keyframe counts as reached (then
  // the count starts again). The route's final keyframe also needs its
  // parallax spread (ParallaxSpread, as a fraction of the image width).
  bool Update(double size_ratio, int matches);
  bool UpdateFinal(double size_ratio, int matches, double parallax);
  void Reset();
  const ReachOptions& options() const { return options_; }

 private:
  ReachOptions options_;
  int frames_ = 0;
  double least_parallax_ = 1e9;  // on the final keyframe
  int rising_frames_ = 0;
};

}  // namespace retrace

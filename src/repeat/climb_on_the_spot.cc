#include "retrace/repeat/climb_on_the_spot.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "retrace/core/statistics.h"

namespace retrace {

Status ClimbOnTheSpotOptions::Check() const {
  if (!(height_within_m >= 0) || !std::isfinite(height_within_m)) {
    return Status::InvalidArgument(
        "climb on the spot: height_within_m must be a finite number of metres >= 0 (0 = off)");
  }
  if (!(max_parallax > 0 && max_parallax < 0.1)) {
    return Status::InvalidArgument("climb on the spot: max_parallax must be in (0, 0.1) of the image width");
  }
  if (min_matches < 4) return Status::InvalidArgument("climb on the spot: min_matches must be >= 4");
  if (!(max_hold_s >= 0) || !std::isfinite(max_hold_s)) {
    return Status::InvalidArgument("climb on the spot: max_hold_s must be a finite number of seconds >= 0");
  }
  return Status::Ok();
}

double HorizontalParallax(const FeatureSet& current, const FeatureSet& reference,
                          const std::vector<FilteredMatch>& matches) {
  if (matches.empty() || current.image_width <= 0) return 0;
  std::vector<double> dx;
  dx.reserve(matches.size());
  for (const FilteredMatch& m : matches) {
    dx.push_back(current.keypoints[static_cast<std::size_t>(m.current)].x -
                 reference.keypoints[static_cast<std::size_t>(m.reference)].x);
  }
  const double median = Median(dx);
  double deviation = 0;
  for (const double d : dx) deviation += std::abs(d - median);
  return deviation / static_cast<double>(dx.size()) / current.image_width;
}

ClimbOnTheSpot::ClimbOnTheSpot(ClimbOnTheSpotOptions options, MatchFilterOptions filter, int segments)
    : options_(options), filter_(filter), still_(static_cast<std::size_t>(std::max(segments, 0)), -1) {}

bool ClimbOnTheSpot::TaughtStill(const KeyframeSet& keyframes, int s) {
  if (!enabled() || s < 0 || static_cast<std::size_t>(s) >= still_.size()) return false;
  signed char& judged = still_[static_cast<std::size_t>(s)];
  if (judged < 0) judged = JudgeStill(keyframes, s) ? 1 : 0;
  return judged == 1;
}

bool ClimbOnTheSpot::JudgeStill(const KeyframeSet& keyframes, int s) const {
  const std::array<int, 2> pair = {s, s + 1};
  if (s + 1 >= keyframes.size() || !keyframes.Fetch(pair).ok()) return false;
  const FeatureSet& start = keyframes.features(s);
  const FeatureSet& end = keyframes.features(s + 1);
  std::vector<BestTwoMatch> nearest;
  keyframes.matcher(s).MatchBestTwo(keyframes.descriptors(s + 1), &nearest);
  std::vector<FilteredMatch> matches;
  const MatchFilterStats stats = FilterMatches(end, start, nearest, SegmentEnd::kAny, filter_, &matches);
  if (!stats.status.ok() || static_cast<int>(matches.size()) < options_.min_matches) return false;
  return HorizontalParallax(end, start, matches) <= options_.max_parallax;
}

bool ClimbOnTheSpot::HeightReached(double height_m, double start_m, double end_m) const {
  if (!enabled() || !std::isfinite(height_m + start_m + end_m) || end_m == start_m) return false;
  const double to_go = end_m > start_m ? end_m - height_m : height_m - end_m;
  return to_go <= options_.height_within_m + 1e-9;  // a reading of 2.9 is 2.8999999999999999
}

bool ClimbOnTheSpot::HoldOver(double seconds_in_segment, double taught_seconds) const {
  const double taught = taught_seconds > 0 && std::isfinite(taught_seconds) ? taught_seconds : 0;
  return enabled() && seconds_in_segment > taught + options_.max_hold_s;
}

}  // namespace retrace

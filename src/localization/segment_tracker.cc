#include "retrace/localization/segment_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "retrace/core/angles.h"

namespace retrace {
namespace {

// The first of the highest scores (ties go to the earlier segment, as the
// localizer's own choice does).
int BestScored(const std::vector<int>& candidates, const std::vector<double>& scores) {
  int best = -1;
  double best_score = 0;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (scores[i] > best_score) {
      best_score = scores[i];
      best = candidates[i];
    }
  }
  return best;
}

// How many degrees `heading_deg` lies outside the arc segment s was taught
// facing (the short way from its start keyframe's heading to its end's): 0
// inside, NaN when a heading is unknown.
double HeadingDistance(const std::vector<double>& keyframe_headings, int segment, double heading_deg) {
  const auto s = static_cast<std::size_t>(segment);
  if (segment < 0 || s + 1 >= keyframe_headings.size()) return std::nan("");
  const double from = keyframe_headings[s], to = keyframe_headings[s + 1];
  if (!std::isfinite(from) || !std::isfinite(to) || !std::isfinite(heading_deg)) return std::nan("");
  const double arc = AngleDifferenceDegrees(to, from);
  const double along = AngleDifferenceDegrees(heading_deg, from);
  if (arc >= 0 ? along >= 0 && along <= arc : along <= 0 && along >= arc) return 0;
  return std::min(std::abs(along), std::abs(AngleDifferenceDegrees(heading_deg, to)));
}

// How far the altitude lies outside segment s's taught heights widened by
// `tolerance`: 0 inside, NaN when a height is unknown.
double HeightDistance(const std::vector<double>& keyframe_heights, int segment, double tolerance, double height_m) {
  const auto s = static_cast<std::size_t>(segment);
  const double low = std::min(keyframe_heights[s], keyframe_heights[s + 1]) - tolerance;
  const double high = std::max(keyframe_heights[s], keyframe_heights[s + 1]) + tolerance;
  if (!std::isfinite(low) || !std::isfinite(high) || !std::isfinite(height_m)) return std::nan("");
  return height_m < low ? low - height_m : height_m > high ? height_m - high : 0.0;
}

}  // namespace

Status SegmentTrackerOptions::Check() const {
  Status status = localizer.Check();
  if (status.ok()) status = sequential_options.Check();
  if (!status.ok()) return status.WithContext("segment tracking");
  if (window_radius < 1) return Status::InvalidArgument("segment tracking: window_radius must be >= 1");
  if (max_window_shift < 0)
    return Status::InvalidArgument("segment tracking: max_window_shift must be >= 0 (0 = unbounded)");
  if (backtrack_frames < 1) return Status::InvalidArgument("segment tracking: backtrack_frames must be >= 1");
  if (!(backtrack_margin >= 0 && backtrack_margin <= 10)) {
    return Status::InvalidArgument("segment tracking: backtrack_margin must be a fraction from 0 to 10");
  }
  if (!(height_sigma_m >= 0) || !std::isfinite(height_sigma_m)) {
    return Status::InvalidArgument("segment tracking: height_sigma_m must be a finite number >= 0 (0 = off)");
  }
  if (!(height_tolerance_m >= 0) || !std::isfinite(height_tolerance_m)) {
    return Status::InvalidArgument("segment tracking: height_tolerance_m must be a finite number >= 0");
  }
  if (!(heading_gate_deg >= 0 && heading_gate_deg <= 180)) {
    return Status::InvalidArgument("segment tracking: heading_gate_deg must be in [0, 180] (0 = off)");
  }
  if (!(heading_floor > 0 && heading_floor <= 1)) {
    return Status::InvalidArgument("segment tracking: heading_floor must be in (0, 1]");
  }
  if (!(height_floor > 0 && height_floor <= 1)) {
    return Status::InvalidArgument("segment tracking: height_floor must be in (0, 1]");
  }
  return Status::Ok();
}

SegmentTracker::SegmentTracker(const KeyframeSet* keyframes, const KeyframeIndex* index, SegmentTrackerOptions options)
    : keyframes_(keyframes),
      options_(options),
      localizer_(keyframes, options.localizer),
      sequential_(options.sequential_options) {
  localizer_.SetIndex(index);
}
SegmentTracker::~SegmentTracker() = default;
SegmentTracker::SegmentTracker(SegmentTracker&&) noexcept = default;
SegmentTracker& SegmentTracker::operator=(SegmentTracker&&) noexcept = default;

Status SegmentTracker::Start(std::optional<int> segment) {
  backtrack_votes_ = 0;
  centre_ = segment.value_or(-1);
  sequential_ = SequentialLocalizer(options_.sequential_options);
  const int segments = keyframes_->segment_count();
  return segment ? sequential_.ResetAt(segments, *segment) : sequential_.Reset(segments);
}

void SegmentTracker::MoveTo(int segment) {
  sequential_.ResetAt(keyframes_->segment_count(), segment);
  backtrack_votes_ = 0;
  centre_ = segment;
}

Status SegmentTracker::SetSegmentDurations(std::vector<double> seconds) {
  if (seconds.size() != static_cast<std::size_t>(keyframes_->segment_count())) {
    return Status::InvalidArgument("segment tracking: " + std::to_string(seconds.size()) + " durations for " +
                                   std::to_string(keyframes_->segment_count()) + " segments");
  }
  // Checked once here rather than every frame: NaN marks a segment whose
  // duration cannot be used, and the filter gives it the fixed split.
  moves_per_second_.resize(seconds.size());
  for (std::size_t s = 0; s < seconds.size(); ++s) {
    const double duration = seconds[s];
    moves_per_second_[s] =
        duration > 0 && std::isfinite(duration) ? 1.0 / duration : std::numeric_limits<double>::quiet_NaN();
  }
  return Status::Ok();
}

Status SegmentTracker::SetKeyframeHeights(std::vector<double> heights_m) {
  return SetPerKeyframe(std::move(heights_m), "heights", &keyframe_heights_);
}

Status SegmentTracker::SetKeyframeHeadings(std::vector<double> headings_deg) {
  return SetPerKeyframe(std::move(headings_deg), "headings", &keyframe_headings_);
}

Status SegmentTracker::SetPerKeyframe(std::vector<double> values, const char* what, std::vector<double>* into) {
  if (values.size() != static_cast<std::size_t>(keyframes_->size())) {
    return Status::InvalidArgument("segment tracking: " + std::to_string(values.size()) + " " + what + " for " +
                                   std::to_string(keyframes_->size()) + " keyframes");
  }
  *into = std::move(values);
  return Status::Ok();
}

// The localizer's scores, each weighed by how well its segment's taught
// heights fit the vehicle's altitude (SegmentTrackerOptions::height_sigma_m)
// and whether it was taught facing the compass's way (heading_gate_deg).
const std::vector<double>& SegmentTracker::Weigh(const LocalizationResult& result, double height_m,
                                                 double heading_deg) {
  weighed_scores_.assign(result.scores.begin(), result.scores.end());
  const double sigma = options_.height_sigma_m;
  const bool by_height = sigma > 0 && std::isfinite(height_m) && !keyframe_heights_.empty();
  const bool by_heading = options_.heading_gate_deg > 0 && std::isfinite(heading_deg) && !keyframe_headings_.empty();
  for (std::size_t i = 0; i < weighed_scores_.size(); ++i) {
    const int s = result.candidates[i];
    const double d = by_height ? HeightDistance(keyframe_heights_, s, options_.height_tolerance_m, height_m) : NAN;
    if (std::isfinite(d))
      weighed_scores_[i] *= std::max(options_.height_floor, std::exp(-0.5 * (d / sigma) * (d / sigma)));
    const double off = by_heading ? HeadingDistance(keyframe_headings_, s, heading_deg) : NAN;
    if (off > options_.heading_gate_deg) weighed_scores_[i] *= options_.heading_floor;
  }
  return weighed_scores_;
}

bool SegmentTracker::HeightFits(int segment, double height_m) const {
  if (keyframe_heights_.empty() || segment < 0 || static_cast<std::size_t>(segment) + 1 >= keyframe_heights_.size()) {
    return false;
  }
  return HeightDistance(keyframe_heights_, segment, options_.height_tolerance_m, height_m) == 0.0;
}

// SegmentTrackerOptions::backtrack_margin: `scores` are per candidate of
// `result`.
bool SegmentTracker::ClearlyBetter(const LocalizationResult& result, const std::vector<double>& scores, int earlier,
                                   int current) const {
  if (!(options_.backtrack_margin > 0)) return true;
  const auto score_of = [&](int s) {
    const auto at = std::find(result.candidates.begin(), result.candidates.end(), s);
    return at == result.candidates.end() ? std::nan("")
                                         : scores[static_cast<std::size_t>(at - result.candidates.begin())];
  };
  const double before = score_of(earlier), now = score_of(current);
  if (std::isnan(before) || std::isnan(now)) return true;
  return before > (1 + options_.backtrack_margin) * now;
}

// SegmentTrackerOptions::height_vetoes_steps_back.
// A move the compass refutes (SegmentTrackerOptions::heading_gate_deg):
// the vehicle faces the way `from` was taught and not `to`'s. Weighing
// alone cannot refuse it: where every segment in the window faces away
// alike, the filter normalizes the weights out.
bool SegmentTracker::HeadingVetoes(int from, int to, double heading_deg) const {
  if (!(options_.heading_gate_deg > 0) || from < 0 || to == from || keyframe_headings_.empty()) return false;
  const double here = HeadingDistance(keyframe_headings_, from, heading_deg);
  const double there = HeadingDistance(keyframe_headings_, to, heading_deg);
  return here <= options_.heading_gate_deg && there > options_.heading_gate_deg;
}

bool SegmentTracker::HeightVetoes(int from, int to, double height_m) const {
  return options_.height_vetoes_steps_back && to < from && HeightFits(from, height_m) && !HeightFits(to, height_m);
}

// The window follows the filter's belief: while the vehicle is lost the
// caller keeps its last segment, but the belief moves on at the teach
// pace, and the segment the vehicle has flown into must be in the window
// when its features come back.
int SegmentTracker::WindowCentre(int segment) const {
  const int believed = believed_segment();
  if (believed < 0) return segment;
  const int shift = options_.max_window_shift;
  if (centre_ < 0 || shift == 0 || std::abs(believed - centre_) <= shift) return believed;
  const std::vector<double>& belief = sequential_.belief();
  const int last = static_cast<int>(belief.size()) - 1;
  const auto first = belief.begin() + std::clamp(centre_ - shift, 0, last);
  const auto end = belief.begin() + std::clamp(centre_ + shift, 0, last) + 1;
  return static_cast<int>(std::max_element(first, end) - belief.begin());
}

int SegmentTracker::believed_segment() const {
  if (!options_.sequential || sequential_.segments() == 0) return -1;
  const std::vector<double>& belief = sequential_.belief();
  return static_cast<int>(std::max_element(belief.begin(), belief.end()) - belief.begin());
}

int SegmentTracker::MostBelievedOf(const std::vector<int>& candidates) const {
  int best = candidates.empty() ? -1 : candidates.front();
  for (int c : candidates) {
    if (sequential_.belief()[static_cast<std::size_t>(c)] > sequential_.belief()[static_cast<std::size_t>(best)])
      best = c;
  }
  return best;
}

// The teach clock's expected moves per segment for this frame; empty when
// the fixed split applies to every segment.
std::span<const double> SegmentTracker::ExpectedMoves(double taught_seconds) {
  if (options_.motion_prior != MotionPrior::kTeachClock || moves_per_second_.empty() || !(taught_seconds >= 0) ||
      !std::isfinite(taught_seconds)) {
    return {};
  }
  expected_moves_.resize(moves_per_second_.size());
  for (std::size_t s = 0; s < moves_per_second_.size(); ++s) expected_moves_[s] = taught_seconds * moves_per_second_[s];
  return expected_moves_;
}

TrackedSegment SegmentTracker::Track(const FeatureSet& current, int segment, bool global, double taught_seconds,
                                     double height_m, double heading_deg) {
  TrackedSegment tracked;
  chosen_ = -1;
  tracked.global = global || segment < 0;
  LocalizationResult& result = tracked.localization;
  // Moving back needs evidence in a row from the furthest of where the
  // caller placed the vehicle and where the belief is.
  const int centre = WindowCentre(segment);
  const int placed = segment;
  if (!tracked.global) segment = std::max(segment, centre);
  result = tracked.global ? localizer_.LocalizeGlobal(current)
                          : localizer_.LocalizeWindow(current, centre, options_.window_radius);
  if (!result.status.ok()) {
    tracked.status = result.status;
    return tracked;
  }
  const std::vector<double>& scores = Weigh(result, height_m, heading_deg);
  int chosen = result.best_segment < 0 ? -1 : BestScored(result.candidates, scores);
  if (options_.sequential) {
    const SequentialUpdate update =
        sequential_.Update(result.candidates, scores, ExpectedMoves(taught_seconds),
                           tracked.global ? UnscoredSegments::kUnlikely : UnscoredSegments::kLikeTheScored);
    if (!update.status.ok()) {
      tracked.status = update.status;
      return tracked;
    }
    // The belief may prefer a segment the localizer did not put first.
    if (result.best_segment >= 0) chosen = update.best_segment;
  }
  const auto scored = [&](int s) {
    return std::find(result.candidates.begin(), result.candidates.end(), s) != result.candidates.end();
  };
  // Never move past the window while tracking: the belief is only trusted
  // inside what was scored.
  if (!tracked.global && chosen >= 0 && !scored(chosen)) chosen = MostBelievedOf(result.candidates);
  const bool steps_back = !tracked.global && chosen >= 0 && chosen < segment;
  if (!steps_back) {
    backtrack_votes_ = 0;
  } else if (HeightVetoes(segment, chosen, height_m) || !ClearlyBetter(result, scores, chosen, segment)) {
    backtrack_votes_ = 0;  // this frame is no evidence for the step back
    chosen = segment;
  } else if (++backtrack_votes_ < options_.backtrack_frames) {
    chosen = segment;
  }
  if (!tracked.global && chosen >= 0 && HeadingVetoes(placed, chosen, heading_deg)) chosen = placed;
  tracked.segment = chosen_ = chosen;
  centre_ = tracked.global ? chosen : centre;
  if (chosen >= 0) tracked.status = ReadChosen(current, scored(chosen), &tracked);
  return tracked;
}

// The chosen segment's evidence and end keyframe matches, from the last
// localization when it scored the segment (`scored`), else from scoring it
// alone (a global search that did not score the filter's choice).
Status SegmentTracker::ReadChosen(const FeatureSet& current, bool scored, TrackedSegment* tracked) {
  const int chosen = tracked->segment;
  LocalizationResult& result = tracked->localization;
  if (scored) return localizer_.LastEvidence(chosen, &tracked->evidence, &result.end_matches);
  const std::vector<int> one = {chosen};
  LocalizationResult single = localizer_.Localize(current, one);
  if (!single.status.ok()) {
    chosen_ = -1;  // nothing to steer by, of any size: the caller counts the vehicle lost
    return Status::Ok();
  }
  result.end_matches = std::move(single.end_matches);
  tracked->evidence = single.evidence.front();
  return Status::Ok();
}

Status SegmentTracker::EndMatchesAnySize(const FeatureSet& current, std::vector<FilteredMatch>* matches) {
  matches->clear();
  if (chosen_ < 0) return Status::FailedPrecondition("segment tracking: the last frame chose no segment");
  return localizer_.LastEndMatchesAnySize(current, chosen_, matches);
}

Status SegmentTracker::EndMatchesBeforeHomography(const FeatureSet& current, std::vector<FilteredMatch>* matches) {
  matches->clear();
  if (chosen_ < 0) return Status::FailedPrecondition("segment tracking: the last frame chose no segment");
  return localizer_.LastEndMatchesBeforeHomography(current, chosen_, matches);
}

Status SegmentTracker::EndMatchesWithin(const FeatureSet& current, SegmentEnd end, double distance_factor,
                                        std::vector<FilteredMatch>* matches) {
  matches->clear();
  if (chosen_ < 0) return Status::FailedPrecondition("segment tracking: the last frame chose no segment");
  return localizer_.LastEndMatchesWithin(current, chosen_, end, distance_factor, matches);
}

}  // namespace retrace

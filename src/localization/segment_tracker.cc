#include "retrace/localization/segment_tracker.h"

#include <algorithm>

namespace retrace {

Status SegmentTrackerOptions::Check() const {
  Status status = localizer.Check();
  if (status.ok()) status = sequential_options.Check();
  if (!status.ok()) return status.WithContext("segment tracking");
  if (window_radius < 1) return Status::InvalidArgument("segment tracking: window_radius must be >= 1");
  if (backtrack_frames < 1) return Status::InvalidArgument("segment tracking: backtrack_frames must be >= 1");
  return Status::Ok();
}

SegmentTracker::SegmentTracker(const KeyframeSet* keyframes, const KeyframeIndex* index,
                               SegmentTrackerOptions options)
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
  sequential_ = SequentialLocalizer(options_.sequential_options);
  const int segments = keyframes_->segment_count();
  return segment ? sequential_.ResetAt(segments, *segment) : sequential_.Reset(segments);
}

void SegmentTracker::MoveTo(int segment) {
  sequential_.ResetAt(keyframes_->segment_count(), segment);
  backtrack_votes_ = 0;
}

TrackedSegment SegmentTracker::Track(const FeatureSet& current, int segment, bool global) {
  TrackedSegment tracked;
  tracked.global = global || segment < 0;
  LocalizationResult& result = tracked.localization;
  result = tracked.global ? localizer_.LocalizeGlobal(current)
                          : localizer_.LocalizeWindow(current, segment, options_.window_radius);
  if (!result.status.ok()) {
    tracked.status = result.status;
    return tracked;
  }
  int chosen = result.best_segment;
  if (options_.sequential) {
    const SequentialUpdate update = sequential_.Update(result.candidates, result.scores);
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
  if (!tracked.global && chosen >= 0 && !scored(chosen)) chosen = result.best_segment;
  if (!tracked.global && chosen >= 0 && chosen < segment) {
    if (++backtrack_votes_ < options_.backtrack_frames) chosen = segment;
  } else {
    backtrack_votes_ = 0;
  }
  tracked.segment = chosen;
  if (chosen < 0) return tracked;
  if (scored(chosen)) {
    tracked.status = localizer_.LastEvidence(chosen, &tracked.evidence, &result.end_matches);
    return tracked;
  }
  // A global search that did not score the filter's choice: score it alone.
  const std::vector<int> one = {chosen};
  LocalizationResult single = localizer_.Localize(current, one);
  if (single.status.ok()) {
    result.end_matches = std::move(single.end_matches);
    tracked.evidence = single.evidence.front();
  }
  return tracked;
}

}  // namespace retrace

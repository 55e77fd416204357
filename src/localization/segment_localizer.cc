#include "retrace/localization/segment_localizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "retrace/core/parallel_for.h"

namespace retrace {
namespace {

using Clock = std::chrono::steady_clock;

double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double Ratio(int matches, int reference_features) {
  return reference_features > 0 ? static_cast<double>(matches) / reference_features : 0.0;
}

}  // namespace

Status LocalizerOptions::Check() const {
  if (global_candidates < 1) {
    return Status::InvalidArgument("localizer: global_candidates must be >= 1, got " +
                                   std::to_string(global_candidates));
  }
  if (threads < 1 || threads > 64) {
    return Status::InvalidArgument("localizer: threads must be 1-64, got " + std::to_string(threads));
  }
  return filter.Check().WithContext("match filter");
}

std::string_view LocalizationMethodName(LocalizationMethod method) {
  switch (method) {
    case LocalizationMethod::kMethodI: return "method1";
    case LocalizationMethod::kMethodII: return "method2";
    case LocalizationMethod::kMethodIII: return "method3";
    case LocalizationMethod::kInlierCount: return "inliers";
  }
  return "unknown";
}

double ScoreSegment(LocalizationMethod method, const SegmentEvidence& e) {
  switch (method) {
    case LocalizationMethod::kMethodI:
      return 0.5 * (Ratio(e.start_plain.after_ransac, e.start_reference_features) +
                    Ratio(e.end_plain.after_ransac, e.end_reference_features));
    case LocalizationMethod::kMethodII:
      return 0.5 * (Ratio(e.start_sized.after_ransac, e.start_reference_features) +
                    Ratio(e.end_sized.after_ransac, e.end_reference_features));
    case LocalizationMethod::kMethodIII:
      return Ratio(e.start_sized.after_ransac, e.start_reference_features) *
             Ratio(e.end_sized.after_ransac, e.end_reference_features);
    case LocalizationMethod::kInlierCount:
      return static_cast<double>(e.start_sized.after_ransac + e.end_sized.after_ransac);
  }
  return 0;
}

double ScoreEntropy(std::span<const double> scores) {
  if (scores.empty()) return 0;
  double sum = 0;
  for (double s : scores) sum += std::max(s, 0.0);
  if (!(sum > 0)) return std::log2(static_cast<double>(scores.size()));
  double entropy = 0;
  for (double s : scores) {
    const double p = std::max(s, 0.0) / sum;
    if (p > 0) entropy -= p * std::log2(p);
  }
  return entropy;
}

// Per keyframe and per call: its nearest-neighbour matches, the distance
// stage (shared by every role) and the role-specific chains. A keyframe is
// the start of one segment and the end of the one before; each role is
// filtered only where a candidate segment needs it.
struct KeyframeWork {
  int keyframe = -1;
  // Taken before the work is shared out: KeyframeSet's accessors keep its
  // eviction order, which is not for two threads to touch.
  const FeatureSet* reference = nullptr;
  const HammingMatcher* matcher = nullptr;
  bool start_needed = false;  // a candidate segment starts here
  bool end_needed = false;    // ... or ends here
  bool plain_done = false;
  bool start_done = false;
  bool end_done = false;
  double match_ms = 0, filter_ms = 0;
  std::vector<BestTwoMatch> nearest;
  std::vector<FilteredMatch> after_distance;
  MatchFilterStats base;  // candidates, after_distance, mean
  MatchFilterStats plain, as_start, as_end;
  std::vector<FilteredMatch> plain_matches, start_matches, end_matches;
};

struct SegmentLocalizer::Impl {
  const KeyframeSet* keyframes = nullptr;
  const KeyframeIndex* index = nullptr;
  LocalizerOptions options;
  std::vector<KeyframeWork> work;     // reused across calls
  std::vector<int> slot_of_keyframe;  // keyframe -> index in work, -1 if unused
  std::vector<int> segments;          // scratch: sorted unique candidates
  std::vector<int> needed;            // scratch: their keyframes
  double match_ms = 0;
  double filter_ms = 0;

  // Matches and filters every keyframe the requested segments need:
  // `plain` the role-free chain (Algorithm 1), `sized` the start and end
  // roles (Algorithm 2).
  Status Prepare(const FeatureSet& current, std::span<const int> requested, bool plain, bool sized);
  KeyframeWork& Work(int keyframe) { return work[slot_of_keyframe[keyframe]]; }
  void MatchAndFilter(const FeatureSet& current, KeyframeWork& w, bool plain, bool sized) const;
  void RunChain(const FeatureSet& current, const KeyframeWork& w, SegmentEnd end, MatchFilterStats* stats,
                std::vector<FilteredMatch>* matches) const;
  // Algorithm 1's stages after the distance one, on `matches` in place: the
  // size relation `end`, then the homography unless told to stop before it.
  // `stats` (may be null) gets the counts.
  enum class Through { kSize, kHomography };
  void SizeThenHomography(const FeatureSet& current, const FeatureSet& reference, SegmentEnd end, Through through,
                          std::vector<FilteredMatch>* matches, MatchFilterStats* stats) const;
  // The last localization's work on segment's end keyframe, once it is sure
  // that segment was scored on these very features.
  Status LastEndWork(const FeatureSet& current, int segment, const KeyframeWork** end);
  SegmentEvidence Evidence(int segment);
  Status Scored(int segment) const {
    if (std::binary_search(segments.begin(), segments.end(), segment)) return Status::Ok();
    return Status::FailedPrecondition("segment " + std::to_string(segment) +
                                      " was not scored by the last localization");
  }
};

Status SegmentLocalizer::Impl::Prepare(const FeatureSet& current, std::span<const int> requested, bool plain,
                                       bool sized) {
  match_ms = filter_ms = 0;
  Status status = options.Check();
  if (!status.ok()) return status;
  if (keyframes == nullptr || keyframes->segment_count() == 0) {
    return Status::FailedPrecondition("the route has " + std::to_string(keyframes ? keyframes->size() : 0) +
                                      " keyframe(s); localization needs at least 2 (one segment)");
  }
  if (current.descriptors.size() != current.keypoints.size()) {
    return Status::InvalidArgument("current features: keypoints and descriptors differ in count");
  }
  if (current.image_width != keyframes->image_width() || current.image_height != keyframes->image_height()) {
    return Status::InvalidArgument(
        "current image is " + std::to_string(current.image_width) + "x" + std::to_string(current.image_height) +
        " but the route was taught at " + std::to_string(keyframes->image_width()) + "x" +
        std::to_string(keyframes->image_height()) + "; scale frames to the taught size first");
  }
  segments.assign(requested.begin(), requested.end());
  std::sort(segments.begin(), segments.end());
  segments.erase(std::unique(segments.begin(), segments.end()), segments.end());
  for (int s : segments) {
    if (s < 0 || s >= keyframes->segment_count()) {
      return Status::InvalidArgument("segment " + std::to_string(s) + " is not on the route (0-" +
                                     std::to_string(keyframes->segment_count() - 1) + ")");
    }
  }
  slot_of_keyframe.assign(keyframes->size(), -1);
  needed.clear();
  for (int s : segments) {
    for (int k : {s, s + 1}) {
      if (slot_of_keyframe[k] < 0) {
        slot_of_keyframe[k] = static_cast<int>(needed.size());
        needed.push_back(k);
      }
    }
  }
  if (work.size() < needed.size()) work.resize(needed.size());
  for (std::size_t slot = 0; slot < needed.size(); ++slot) {
    KeyframeWork& w = work[slot];
    w.keyframe = needed[slot];
    w.start_needed = w.end_needed = false;
  }
  for (int s : segments) {
    Work(s).start_needed = true;
    Work(s + 1).end_needed = true;
  }
  // A route read on demand brings the keyframes in before matching, so that
  // one that cannot be read fails the call instead of scoring zero
  // (`needed` is ascending, as the segments are).
  status = keyframes->Fetch(needed);
  if (!status.ok()) return status.WithContext("localization");
  for (std::size_t slot = 0; slot < needed.size(); ++slot) {
    work[slot].reference = &keyframes->features(needed[slot]);
    work[slot].matcher = &keyframes->matcher(needed[slot]);
  }
  // Each keyframe's work is independent of the others' (the matchers and
  // features are only read), so they are shared out over the threads.
  ParallelFor(static_cast<int>(needed.size()), options.threads,
              [&](int slot) { MatchAndFilter(current, work[static_cast<std::size_t>(slot)], plain, sized); });
  for (std::size_t slot = 0; slot < needed.size(); ++slot) {
    match_ms += work[slot].match_ms;
    filter_ms += work[slot].filter_ms;
  }
  return Status::Ok();
}

void SegmentLocalizer::Impl::MatchAndFilter(const FeatureSet& current, KeyframeWork& w, bool plain, bool sized) const {
  const auto start = Clock::now();
  w.matcher->MatchBestTwo(current.descriptors, &w.nearest);
  const auto filter_start = Clock::now();
  w.match_ms = std::chrono::duration<double, std::milli>(filter_start - start).count();
  w.base = MatchFilterStats{};
  for (const BestTwoMatch& m : w.nearest) w.base.candidates += m.best_train >= 0 ? 1 : 0;
  w.base.mean_distance = FilterByDistance(w.nearest, options.filter.distance_factor, &w.after_distance);
  w.base.after_distance = static_cast<int>(w.after_distance.size());
  w.plain_done = plain;
  if (plain) RunChain(current, w, SegmentEnd::kAny, &w.plain, &w.plain_matches);
  w.start_done = sized && w.start_needed;
  if (w.start_done) RunChain(current, w, SegmentEnd::kStart, &w.as_start, &w.start_matches);
  w.end_done = sized && w.end_needed;
  if (w.end_done) RunChain(current, w, SegmentEnd::kEnd, &w.as_end, &w.end_matches);
  w.filter_ms = MillisecondsSince(filter_start);
}

void SegmentLocalizer::Impl::RunChain(const FeatureSet& current, const KeyframeWork& w, SegmentEnd end,
                                      MatchFilterStats* stats, std::vector<FilteredMatch>* matches) const {
  *stats = w.base;
  matches->assign(w.after_distance.begin(), w.after_distance.end());
  SizeThenHomography(current, *w.reference, end, Through::kHomography, matches, stats);
}

void SegmentLocalizer::Impl::SizeThenHomography(const FeatureSet& current, const FeatureSet& reference, SegmentEnd end,
                                                Through through, std::vector<FilteredMatch>* matches,
                                                MatchFilterStats* stats) const {
  FilterBySize(current, reference, end, options.filter.size_tolerance, matches);
  if (stats != nullptr) stats->after_size = static_cast<int>(matches->size());
  if (through == Through::kHomography && options.filter.use_ransac) {
    const bool found = FilterByHomography(current, reference, options.filter, matches);
    if (stats != nullptr) stats->homography_found = found;
  }
  if (stats != nullptr) stats->after_ransac = static_cast<int>(matches->size());
}

SegmentEvidence SegmentLocalizer::Impl::Evidence(int segment) {
  SegmentEvidence e;
  e.segment = segment;
  const KeyframeWork& start = Work(segment);
  const KeyframeWork& end = Work(segment + 1);
  e.start_reference_features = static_cast<int>(keyframes->features(segment).size());
  e.end_reference_features = static_cast<int>(keyframes->features(segment + 1).size());
  if (start.plain_done) e.start_plain = start.plain;
  if (end.plain_done) e.end_plain = end.plain;
  if (start.start_done) e.start_sized = start.as_start;
  if (end.end_done) e.end_sized = end.as_end;
  return e;
}

SegmentLocalizer::SegmentLocalizer(const KeyframeSet* keyframes, LocalizerOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->keyframes = keyframes;
  impl_->options = options;
}
SegmentLocalizer::~SegmentLocalizer() = default;
SegmentLocalizer::SegmentLocalizer(SegmentLocalizer&&) noexcept = default;
SegmentLocalizer& SegmentLocalizer::operator=(SegmentLocalizer&&) noexcept = default;

const LocalizerOptions& SegmentLocalizer::options() const { return impl_->options; }

LocalizationResult SegmentLocalizer::Localize(const FeatureSet& current, std::span<const int> segments) {
  const auto start = Clock::now();
  LocalizationResult result;
  result.method = impl_->options.method;
  const bool plain = result.method == LocalizationMethod::kMethodI;
  result.status = impl_->Prepare(current, segments, plain, !plain);
  if (!result.status.ok()) return result;
  result.candidates = impl_->segments;
  result.scores.reserve(result.candidates.size());
  result.evidence.reserve(result.candidates.size());
  for (int s : result.candidates) {
    result.evidence.push_back(impl_->Evidence(s));
    const double score = ScoreSegment(result.method, result.evidence.back());
    result.scores.push_back(score);
    // Ties go to the earlier segment: the vehicle has not passed it yet.
    if (score > result.best_score) {
      result.best_score = score;
      result.best_segment = s;
    }
  }
  result.entropy = ScoreEntropy(result.scores);
  if (result.best_segment >= 0) {
    KeyframeWork& end = impl_->Work(result.best_segment + 1);
    result.end_matches = plain ? end.plain_matches : end.end_matches;
  }
  result.match_milliseconds = impl_->match_ms;
  result.filter_milliseconds = impl_->filter_ms;
  result.total_milliseconds = MillisecondsSince(start);
  return result;
}

Status SegmentLocalizer::LastEvidence(int segment, SegmentEvidence* evidence, std::vector<FilteredMatch>* end_matches) {
  Status status = impl_->Scored(segment);
  if (!status.ok()) return status;
  *evidence = impl_->Evidence(segment);
  const KeyframeWork& end = impl_->Work(segment + 1);
  const bool plain = impl_->options.method == LocalizationMethod::kMethodI;
  end_matches->assign(plain ? end.plain_matches.begin() : end.end_matches.begin(),
                      plain ? end.plain_matches.end() : end.end_matches.end());
  return Status::Ok();
}

namespace {

// The last localization's matches index `current`'s keypoints: a caller
// that passes other features would read matches that are not theirs.
Status CheckSameFeatures(const FeatureSet& current, const KeyframeWork& work) {
  const auto foreign = [&](const FilteredMatch& m) {
    return m.current < 0 || static_cast<std::size_t>(m.current) >= current.keypoints.size();
  };
  if (std::any_of(work.after_distance.begin(), work.after_distance.end(), foreign)) {
    return Status::InvalidArgument("these are not the features the last localization was given");
  }
  return Status::Ok();
}

}  // namespace

Status SegmentLocalizer::Impl::LastEndWork(const FeatureSet& current, int segment, const KeyframeWork** end) {
  Status status = Scored(segment);
  if (!status.ok()) return status;
  *end = &Work(segment + 1);
  return CheckSameFeatures(current, **end);
}

Status SegmentLocalizer::LastEndMatchesAnySize(const FeatureSet& current, int segment,
                                               std::vector<FilteredMatch>* end_matches) {
  end_matches->clear();
  Status status = impl_->Scored(segment);
  if (!status.ok()) return status;
  const KeyframeWork& end = impl_->Work(segment + 1);
  if (end.plain_done) {
    end_matches->assign(end.plain_matches.begin(), end.plain_matches.end());
    return Status::Ok();
  }
  status = CheckSameFeatures(current, end);
  if (!status.ok()) return status;
  MatchFilterStats stats;
  impl_->RunChain(current, end, SegmentEnd::kAny, &stats, end_matches);
  return Status::Ok();
}

Status SegmentLocalizer::LastEndMatchesBeforeHomography(const FeatureSet& current, int segment,
                                                        std::vector<FilteredMatch>* end_matches) {
  end_matches->clear();
  const KeyframeWork* end = nullptr;
  const Status status = impl_->LastEndWork(current, segment, &end);
  if (!status.ok()) return status;
  end_matches->assign(end->after_distance.begin(), end->after_distance.end());
  impl_->SizeThenHomography(current, *end->reference, SegmentEnd::kEnd, Impl::Through::kSize, end_matches, nullptr);
  return Status::Ok();
}

Status SegmentLocalizer::LastEndMatchesWithin(const FeatureSet& current, int segment, SegmentEnd end,
                                              double distance_factor, std::vector<FilteredMatch>* end_matches) {
  end_matches->clear();
  if (!(distance_factor > 0) || !std::isfinite(distance_factor)) {
    return Status::InvalidArgument("localization: a distance factor must be a positive number");
  }
  const KeyframeWork* work = nullptr;
  const Status status = impl_->LastEndWork(current, segment, &work);
  if (!status.ok()) return status;
  FilterByDistance(work->nearest, distance_factor, end_matches);
  impl_->SizeThenHomography(current, *work->reference, end, Impl::Through::kHomography, end_matches, nullptr);
  return Status::Ok();
}

void SegmentLocalizer::SetIndex(const KeyframeIndex* index) { impl_->index = index; }

LocalizationResult SegmentLocalizer::LocalizeGlobal(const FeatureSet& current) {
  const int n = impl_->keyframes ? impl_->keyframes->segment_count() : 0;
  if (impl_->index != nullptr && n > 0) {
    if (impl_->index->keyframes() != impl_->keyframes->size()) {
      LocalizationResult result;
      result.status =
          Status::FailedPrecondition("keyframe index covers " + std::to_string(impl_->index->keyframes()) +
                                     " keyframes but the route has " + std::to_string(impl_->keyframes->size()));
      return result;
    }
    const auto start = Clock::now();
    std::vector<int> top;
    Status status = impl_->index->CandidateSegments(current, impl_->options.global_candidates, &top);
    if (!status.ok()) {
      LocalizationResult result;
      result.status = status;
      return result;
    }
    std::vector<int> candidates;
    for (int s : top) {
      for (int t = std::max(0, s - 1); t <= std::min(n - 1, s + 1); ++t) candidates.push_back(t);
    }
    const double index_ms = MillisecondsSince(start);
    LocalizationResult result = Localize(current, candidates);
    result.total_milliseconds += index_ms;
    return result;
  }
  std::vector<int> all(n);
  for (int s = 0; s < n; ++s) all[s] = s;
  return Localize(current, all);
}

LocalizationResult SegmentLocalizer::LocalizeWindow(const FeatureSet& current, int center, int radius) {
  const int n = impl_->keyframes ? impl_->keyframes->segment_count() : 0;
  std::vector<int> window;
  for (int s = std::max(0, center - radius); s <= std::min(n - 1, center + radius); ++s) {
    window.push_back(s);
  }
  if (window.empty() && n > 0) {
    LocalizationResult result;
    result.status = Status::InvalidArgument("window around segment " + std::to_string(center) +
                                            " holds no segment of the route (0-" + std::to_string(n - 1) + ")");
    return result;
  }
  return Localize(current, window);
}

Status SegmentLocalizer::ComputeEvidence(const FeatureSet& current, std::span<const int> segments,
                                         std::vector<SegmentEvidence>* evidence) {
  evidence->clear();
  Status status = impl_->Prepare(current, segments, true, true);
  if (!status.ok()) return status;
  for (int s : impl_->segments) evidence->push_back(impl_->Evidence(s));
  return Status::Ok();
}

}  // namespace retrace

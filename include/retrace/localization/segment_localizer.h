#pragma once

#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/localization/match_filter.h"

namespace retrace {

// How a segment is scored from the matches with its two keyframes
// (Section 4 of the seed paper; a and b are the surviving matches with
// keyframes s and s + 1, |Ref_s| and |Ref_s+1| their feature counts).
enum class LocalizationMethod {
  // Eq. 1: (a / |Ref_s| + b / |Ref_s+1|) / 2 after Algorithm 1 (distance
  // filter + RANSAC).
  kMethodI,
  // Eq. 2: the same average after Algorithm 2 (distance filter, feature-size
  // relation, RANSAC).
  kMethodII,
  // Eq. 5-9: p({F^M} | Seg_s) = (a / |Ref_s|) (b / |Ref_s+1|) after
  // Algorithm 2, with the paper's uniform prior p(Seg_s).
  kMethodIII,
  // retrace's own: a + b after Algorithm 2, not divided by the keyframes'
  // feature counts. Dividing lets a keyframe with few features win on a
  // handful of chance inliers; raw inlier counts measure the evidence
  // itself (docs/localization.md has the figures).
  kInlierCount,
};

std::string_view LocalizationMethodName(LocalizationMethod method);

struct LocalizerOptions {
  LocalizationMethod method = LocalizationMethod::kMethodIII;
  MatchFilterOptions filter;
  // With a KeyframeIndex set, global localization verifies only the index's
  // best `global_candidates` segments and their neighbours (which share a
  // keyframe, so cost little more) instead of every segment.
  int global_candidates = 3;
  // Threads the keyframes are matched and filtered on, the caller's
  // included. The results do not depend on it. 1 for a single-core
  // computer, where a second thread would only compete.
  int threads = 2;
  Status Check() const;
};

// What one segment's two keyframes said about the current image.
struct SegmentEvidence {
  int segment = -1;
  int start_reference_features = 0;  // |Ref_s|
  int end_reference_features = 0;    // |Ref_s+1|
  // Algorithm 1 (Method I): no size relation.
  MatchFilterStats start_plain;
  MatchFilterStats end_plain;
  // Algorithm 2 (Methods II, III, inlier count): size relation by role.
  MatchFilterStats start_sized;
  MatchFilterStats end_sized;
};

// The score `method` gives a segment from its evidence.
double ScoreSegment(LocalizationMethod method, const SegmentEvidence& evidence);

// Eq. 10: entropy in bits of the candidates' scores normalised to sum to 1
// (the paper leaves the normalisation implicit; without it the "entropy"
// of Method III's tiny products is not a distribution's). All-zero scores
// are treated as uniform, i.e. log2(n): nothing is known.
double ScoreEntropy(std::span<const double> scores);

struct LocalizationResult {
  Status status;
  LocalizationMethod method = LocalizationMethod::kMethodIII;
  int best_segment = -1;  // -1 when there were no candidates or no matches
  double best_score = 0;
  std::vector<int> candidates;  // segments scored, ascending
  std::vector<double> scores;   // scores[i] belongs to candidates[i]
  std::vector<SegmentEvidence> evidence;
  double entropy = 0;  // Eq. 10 over the candidates
  // Matches that survived Algorithm 2 between the current image and the
  // winning segment's end keyframe (s + 1): what the funnel-lane controller
  // steers by (Algorithm 3, line 12).
  std::vector<FilteredMatch> end_matches;
  // Summed over the keyframes (processor time, so with several threads
  // more than the call's wall time).
  double match_milliseconds = 0;   // Hamming matching
  double filter_milliseconds = 0;  // distance, size and RANSAC stages
  double total_milliseconds = 0;
};

// Scores route segments against the current image's features. Matches
// against each keyframe are computed once per call and shared by the two
// segments that keyframe bounds. Not thread-safe (it keeps scratch buffers
// so that repeat steps do not allocate); use one per thread.
class SegmentLocalizer {
 public:
  // `keyframes` must outlive the localizer.
  SegmentLocalizer(const KeyframeSet* keyframes, LocalizerOptions options = {});
  ~SegmentLocalizer();
  SegmentLocalizer(SegmentLocalizer&&) noexcept;
  SegmentLocalizer& operator=(SegmentLocalizer&&) noexcept;

  const LocalizerOptions& options() const;

  // Scores the given segments (any order, duplicates ignored).
  LocalizationResult Localize(const FeatureSet& current, std::span<const int> segments);
  // Global localization: every segment of the route, or with an index set,
  // the index's candidates only.
  LocalizationResult LocalizeGlobal(const FeatureSet& current);

  // Speeds up LocalizeGlobal on long routes; nullptr = exhaustive. The index
  // must be built from the same keyframes and outlive the localizer.
  void SetIndex(const KeyframeIndex* index);
  // Segments [center - radius, center + radius] clipped to the route: the
  // paper's window of 3-4 keyframes is radius 1 (Section 7).
  LocalizationResult LocalizeWindow(const FeatureSet& current, int center, int radius);

  // What the last Localize / LocalizeGlobal / LocalizeWindow call found for
  // `segment`, one of its candidates: its evidence and the matches with its
  // end keyframe that survived Algorithm 2. A tracker that prefers another
  // candidate than the best one steers by these without localizing again.
  // FailedPrecondition when the last call did not score `segment`.
  Status LastEvidence(int segment, SegmentEvidence* evidence, std::vector<FilteredMatch>* end_matches);
  // The last call's matches with `segment`'s end keyframe through
  // Algorithm 1's chain (distance and RANSAC, no size relation): every
  // feature of the end keyframe seen again, whatever its size. `current`
  // must be the features that call was given. Computed on demand from the
  // call's Hamming matches (one RANSAC). FailedPrecondition as LastEvidence.
  Status LastEndMatchesAnySize(const FeatureSet& current, int segment, std::vector<FilteredMatch>* end_matches);
  // The last call's matches with `segment`'s end keyframe after Algorithm
  // 2's distance and size stages, before its homography: the homography
  // keeps the points that move as the distant scene does, and leaves out
  // the near ones whose parallax tells where the vehicle is (the epipole of
  // control/lateral_offset.h). FailedPrecondition as LastEvidence.
  Status LastEndMatchesBeforeHomography(const FeatureSet& current, int segment,
                                        std::vector<FilteredMatch>* end_matches);
  // The last call's matches with `segment`'s end keyframe through the
  // chain for `end` (kAny: Algorithm 1's; kEnd: Algorithm 2's) with the
  // distance stage's factor replaced by `distance_factor`: a looser one
  // keeps the right matches whose distances a changed light has raised past
  // the paper's limit (docs/simulator.md, "What a changed light does to the
  // matches"). One distance pass and one RANSAC on the call's Hamming
  // matches. FailedPrecondition as LastEvidence.
  Status LastEndMatchesWithin(const FeatureSet& current, int segment, SegmentEnd end, double distance_factor,
                              std::vector<FilteredMatch>* end_matches);

  // The evidence of the given segments with both the plain and the sized
  // filter chains, so that every method can be scored from one pass (eval).
  Status ComputeEvidence(const FeatureSet& current, std::span<const int> segments,
                         std::vector<SegmentEvidence>* evidence);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

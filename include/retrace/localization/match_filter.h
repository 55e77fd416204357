#pragma once

#include <cstdint>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace {

// Which side of a segment a reference keyframe sits on, relative to the
// current image. The camera flies forward, so a landmark seen from inside
// segment s looks larger than in keyframe s (behind the vehicle) and smaller
// than in keyframe s+1 (ahead of it): the feature-size relation of the seed
// paper's Algorithm 2, lines 5-11.
enum class SegmentEnd {
  kAny,    // no size relation (Method I, Algorithm 1)
  kStart,  // keyframe s: keep current.size >= reference.size
  kEnd,    // keyframe s+1: keep current.size <= reference.size
};

struct MatchFilterOptions {
  // Algorithm 1 line 3 / Algorithm 2 line 4: drop a match whose Hamming
  // distance exceeds distance_factor x the mean distance of all candidate
  // matches. Paper: 0.5. Must be > 0; larger keeps more.
  double distance_factor = 0.5;
  // Slack on the feature-size relation, as a fraction of the reference
  // feature's size: kStart keeps current >= (1 - tolerance) x reference,
  // kEnd keeps current <= (1 + tolerance) x reference. Paper: 0 (strict).
  double size_tolerance = 0.0;
  // RANSAC homography (Algorithm 1 line 4, Algorithm 2 lines 12-13), run
  // with OpenCV's USAC framework configured as plain RANSAC (uniform
  // sampling, inlier counting) so that the seed below is honoured.
  // Reprojection threshold in pixels of the current image. The paper gives
  // none; 3 px is OpenCV's default and suits 640x480 images.
  double ransac_reprojection_px = 3.0;
  // Probability that the returned homography is outlier-free.
  double ransac_confidence = 0.995;
  int ransac_max_iterations = 2000;
  // Fixed so that the same frames give the same matches on every run.
  int ransac_seed = 20160527;
  // Below this many matches RANSAC has nothing to vote on: the stage keeps
  // none (a homography needs 4; with exactly 4 every match "fits").
  int ransac_min_matches = 8;
  // When false the RANSAC stage is skipped (for diagnostics only).
  bool use_ransac = true;

  Status Check() const;
};

// One surviving correspondence: current feature -> reference feature.
struct FilteredMatch {
  int current = -1;
  int reference = -1;
  int distance = 0;
};

// Counts after each stage of Algorithms 1 and 2, for plots and diagnostics.
// candidates -> after_distance -> after_size -> after_ransac.
struct MatchFilterStats {
  Status status;
  int candidates = 0;      // F^{M,1}: current features with a nearest reference
  int after_distance = 0;  // F^{M,2}
  int after_size = 0;      // F^{M,3} (= after_distance for SegmentEnd::kAny)
  int after_ransac = 0;    // F^{M,3*} (Method I) or F^{M,4} (Methods II, III)
  double mean_distance = 0;
  bool homography_found = false;

  int removed_by_distance() const { return candidates - after_distance; }
  int removed_by_size() const { return after_distance - after_size; }
  int removed_by_ransac() const { return after_size - after_ransac; }
};

// The distance-to-mean stage alone: keeps nearest-neighbour matches whose
// distance is <= factor x the mean over all queries that have a neighbour.
// Returns the mean. Shared by every segment end, so it is computed once per
// keyframe.
double FilterByDistance(const std::vector<BestTwoMatch>& nearest, double distance_factor,
                        std::vector<FilteredMatch>* kept);

// The feature-size stage alone (Algorithm 2, lines 5-11).
void FilterBySize(const FeatureSet& current, const FeatureSet& reference, SegmentEnd end, double size_tolerance,
                  std::vector<FilteredMatch>* matches);

// The full chain of Algorithm 1 (end = kAny) or Algorithm 2 (kStart/kEnd):
// distance filter, size relation, RANSAC homography. `nearest[q]` is the
// nearest reference descriptor of current feature q (HammingMatcher with the
// reference as train set). Survivors are written to *out.
MatchFilterStats FilterMatches(const FeatureSet& current, const FeatureSet& reference,
                               const std::vector<BestTwoMatch>& nearest, SegmentEnd end,
                               const MatchFilterOptions& options, std::vector<FilteredMatch>* out);

// RANSAC on matches that already passed the earlier stages; keeps inliers
// in place. Returns whether a homography was found.
bool FilterByHomography(const FeatureSet& current, const FeatureSet& reference, const MatchFilterOptions& options,
                        std::vector<FilteredMatch>* matches);

}  // namespace retrace

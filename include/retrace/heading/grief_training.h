#pragma once

// Training a BRIEF test pattern for seasonal robustness, in the spirit of
// GRIEF (Krajnik et al., "Image features for visual teach-and-repeat
// navigation in changing environments", RAS 2017): an evolutionary search
// that keeps the comparisons which agree on correct matches and disagree on
// wrong ones, and redraws the worst each generation.

#include <cstdint>
#include <memory>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/brief.h"
#include "retrace/features/integral_image.h"
#include "retrace/features/keypoint.h"
#include "retrace/heading/heading_registration.h"

namespace retrace {

// One place seen twice, detected once; descriptors are recomputed for
// every candidate pattern.
struct TrainingPair {
  std::shared_ptr<IntegralImage> a, b;
  std::vector<Keypoint> keypoints_a, keypoints_b;
  double dx = 0;     // true shift x_b - x_a
  ShiftCurve image;  // the whole-image cue, used when vote.image_weight > 0
};

struct GriefOptions {
  int generations = 100;
  int replaced_per_generation = 10;  // of 256 tests
  double tolerance = 35;             // a match or an estimate is right within this
  ShiftVoteOptions vote;
  // The descriptor being trained; its `pattern` is ignored (the candidate
  // pattern replaces it), everything else applies.
  BriefOptions descriptor;
  std::uint64_t seed = 20170101;
  // Keep the generation with the largest share of matches agreeing with
  // the shifts instead of the one with the fewest wrong estimates: right
  // when the shifts were estimated with the starting pattern (training on
  // images without truth), whose own estimates are right by definition.
  bool select_by_agreement = false;
  // OK, or InvalidArgument naming the field out of range.
  Status Check() const;
};

struct GriefResult {
  Status status;
  // The generation kept: fewest training errors, or the largest share of
  // agreeing matches with select_by_agreement.
  BriefPattern pattern{};
  int best_generation = 0;
  std::vector<double> error_rate_by_generation;      // on the training pairs
  std::vector<double> right_fraction_by_generation;  // share of matches agreeing with the shift
};

GriefResult TrainGriefPattern(const std::vector<TrainingPair>& pairs, const BriefPattern& start,
                              const GriefOptions& options);

// One search per start pattern (a pattern ensemble trained member by
// member), the k-th seeded options.seed + k. Never empty; when a search
// fails, the first result carries its status.
std::vector<GriefResult> TrainGriefEnsemble(const std::vector<TrainingPair>& pairs,
                                            const std::vector<BriefPattern>& starts, const GriefOptions& options);

// The shift x_b - x_a that `pattern` estimates for one pair (NaN when
// nothing matched).
double EstimatePairShift(const TrainingPair& pair, const BriefPattern& pattern, const GriefOptions& options);

// Heading error rate of `pattern` on `pairs` (the same protocol).
double HeadingErrorRate(const std::vector<TrainingPair>& pairs, const BriefPattern& pattern,
                        const GriefOptions& options);

// The same for an ensemble: each pattern matched on its own, the votes of
// all pooled (EstimateShiftFromVotes).
double HeadingErrorRate(const std::vector<TrainingPair>& pairs, const std::vector<BriefPattern>& patterns,
                        const GriefOptions& options);

}  // namespace retrace

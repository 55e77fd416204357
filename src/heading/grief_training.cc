#include "retrace/heading/grief_training.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <utility>

namespace retrace {

Status GriefOptions::Check() const {
  if (generations < 1 || generations > 100000) {
    return Status::InvalidArgument("GRIEF: generations must be in [1, 100000]");
  }
  if (replaced_per_generation < 1 || replaced_per_generation > 256) {
    return Status::InvalidArgument("GRIEF: replaced_per_generation must be in [1, 256] (of 256 tests)");
  }
  if (!(tolerance > 0)) return Status::InvalidArgument("GRIEF: tolerance must be > 0 px");
  Status status = vote.Check();
  if (status.ok()) status = descriptor.Check();
  return status.ok() ? status : status.WithContext("GRIEF");
}
namespace {

struct PairOutcome {
  bool wrong = true;
  Detected a, b;
  std::vector<std::pair<int, int>> matches;
};

// Describes both views with `brief` and matches them; `wrong` unset.
PairOutcome Describe(const TrainingPair& pair, BriefExtractor& brief, const GriefOptions& options) {
  PairOutcome out;
  auto describe = [&](const IntegralImage& integral, std::vector<Keypoint> keypoints) {
    FeatureSet f;
    brief.Compute(integral, &keypoints, &f.descriptors);
    f.keypoints = std::move(keypoints);
    return FromFeatureSet(f);
  };
  out.a = describe(*pair.a, pair.keypoints_a);
  out.b = describe(*pair.b, pair.keypoints_b);
  out.matches = MatchForHeading(out.a, out.b, options.vote);
  return out;
}

PairOutcome Evaluate(const TrainingPair& pair, BriefExtractor& brief, const GriefOptions& options) {
  PairOutcome out = Describe(pair, brief, options);
  const double estimate = EstimateShift(out.a, out.b, out.matches, options.vote, &pair.image);
  out.wrong = !(std::abs(estimate - pair.dx) <= options.tolerance);
  return out;
}

// The caller's descriptor (its smoothing box included) with `pattern`'s tests.
BriefExtractor MakeExtractor(const BriefPattern& pattern, const GriefOptions& options) {
  BriefOptions descriptor = options.descriptor;
  descriptor.pattern = std::make_shared<const BriefPattern>(pattern);
  return BriefExtractor(descriptor);
}

bool Bit(const cv::Mat& descriptors, int row, int test) {
  return (descriptors.ptr<std::uint8_t>(row)[test / 8] >> (7 - test % 8)) & 1;
}

}  // namespace

double EstimatePairShift(const TrainingPair& pair, const BriefPattern& pattern, const GriefOptions& options) {
  BriefExtractor brief = MakeExtractor(pattern, options);
  const PairOutcome outcome = Describe(pair, brief, options);
  return EstimateShift(outcome.a, outcome.b, outcome.matches, options.vote, &pair.image);
}

double HeadingErrorRate(const std::vector<TrainingPair>& pairs, const BriefPattern& pattern,
                        const GriefOptions& options) {
  return HeadingErrorRate(pairs, std::vector<BriefPattern>{pattern}, options);
}

double HeadingErrorRate(const std::vector<TrainingPair>& pairs, const std::vector<BriefPattern>& patterns,
                        const GriefOptions& options) {
  if (pairs.empty() || patterns.empty()) return 0;
  std::vector<BriefExtractor> briefs;
  for (const BriefPattern& pattern : patterns) briefs.push_back(MakeExtractor(pattern, options));
  int wrong = 0;
  for (const TrainingPair& pair : pairs) {
    std::vector<double> votes;
    for (BriefExtractor& brief : briefs) {
      const PairOutcome outcome = Describe(pair, brief, options);
      AppendVotes(outcome.a, outcome.b, outcome.matches, options.vote, &votes);
    }
    const double estimate = EstimateShiftFromVotes(std::move(votes), options.vote, &pair.image);
    wrong += std::abs(estimate - pair.dx) <= options.tolerance ? 0 : 1;
  }
  return static_cast<double>(wrong) / static_cast<double>(pairs.size());
}

GriefResult TrainGriefPattern(const std::vector<TrainingPair>& pairs, const BriefPattern& start,
                              const GriefOptions& options) {
  GriefResult result;
  if (pairs.empty()) {
    result.status = Status::InvalidArgument("GRIEF: no training pairs");
    return result;
  }
  result.status = options.Check();
  if (!result.status.ok()) return result;
  std::mt19937_64 random(options.seed);

  BriefPattern pattern = start;
  double best_error = 2;
  double best_right_fraction = -1;
  for (int generation = 0; generation <= options.generations; ++generation) {
    BriefExtractor brief = MakeExtractor(pattern, options);
    std::vector<double> fitness(kBriefTests, 0.0);
    int wrong = 0;
    double right_fraction = 0;  // mean over pairs of the share of matches that agree with dx
    for (const TrainingPair& pair : pairs) {
      const PairOutcome outcome = Evaluate(pair, brief, options);
      wrong += outcome.wrong ? 1 : 0;
      // Reward a test for agreeing on matches consistent with the true
      // shift and for disagreeing on the others, each side normalised so
      // the many wrong matches do not drown the few right ones.
      std::vector<bool> right(outcome.matches.size());
      int right_count = 0;
      const double vertical_centre = VerticalShiftCentre(outcome.a, outcome.b, outcome.matches, options.vote);
      for (std::size_t m = 0; m < outcome.matches.size(); ++m) {
        const cv::Point2f d = outcome.b.points[outcome.matches[m].second] - outcome.a.points[outcome.matches[m].first];
        right[m] = std::abs(d.x - pair.dx) <= options.tolerance &&
                   std::abs(d.y - vertical_centre) < options.vote.vertical_limit;
        right_count += right[m] ? 1 : 0;
      }
      const int wrong_count = static_cast<int>(outcome.matches.size()) - right_count;
      right_fraction +=
          static_cast<double>(right_count) / static_cast<double>(std::max<std::size_t>(outcome.matches.size(), 1));
      for (std::size_t m = 0; m < outcome.matches.size(); ++m) {
        const double weight = right[m] ? 1.0 / std::max(right_count, 1) : -1.0 / std::max(wrong_count, 1);
        for (int t = 0; t < kBriefTests; ++t) {
          const bool agree = Bit(outcome.a.descriptors, outcome.matches[m].first, t) ==
                             Bit(outcome.b.descriptors, outcome.matches[m].second, t);
          fitness[t] += agree ? weight : -weight;
        }
      }
    }
    const double error = static_cast<double>(wrong) / static_cast<double>(pairs.size());
    result.error_rate_by_generation.push_back(error);
    right_fraction /= static_cast<double>(pairs.size());
    result.right_fraction_by_generation.push_back(right_fraction);
    // Fewest wrong estimates first; among equals, the most matches that
    // agree with the shift.
    const bool better = options.select_by_agreement
                            ? right_fraction > best_right_fraction
                            : error < best_error || (error == best_error && right_fraction > best_right_fraction);
    if (better) {
      best_error = error;
      best_right_fraction = right_fraction;
      result.pattern = pattern;
      result.best_generation = generation;
    }
    if (generation == options.generations) break;
    std::vector<int> order(kBriefTests);
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + options.replaced_per_generation, order.end(),
                      [&](int x, int y) { return fitness[x] < fitness[y]; });
    // New tests come from the distribution of the default pattern, G II.
    const BriefPattern fresh = RandomBriefPattern(random());
    for (int r = 0; r < options.replaced_per_generation; ++r) pattern[order[r]] = fresh[r];
  }
  return result;
}

std::vector<GriefResult> TrainGriefEnsemble(const std::vector<TrainingPair>& pairs,
                                            const std::vector<BriefPattern>& starts, const GriefOptions& options) {
  std::vector<GriefResult> out;
  if (starts.empty()) {
    out.emplace_back().status = Status::InvalidArgument("GRIEF: an ensemble needs at least one start pattern");
    return out;
  }
  for (std::size_t k = 0; k < starts.size(); ++k) {
    GriefOptions member = options;
    member.seed = options.seed + k;
    out.push_back(TrainGriefPattern(pairs, starts[k], member));
    if (!out.back().status.ok()) {
      out.front().status = out.back().status;
      break;
    }
  }
  return out;
}

}  // namespace retrace

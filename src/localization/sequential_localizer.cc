#include "retrace/localization/sequential_localizer.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace retrace {

Status SequentialOptions::Check() const {
  for (double p : {stay, advance, skip, back}) {
    if (!(p >= 0) || !std::isfinite(p)) {
      return Status::InvalidArgument("sequential: motion probabilities must be finite and >= 0");
    }
  }
  if (!(stay + advance + skip + back > 0)) {
    return Status::InvalidArgument("sequential: stay + advance + skip + back must be > 0");
  }
  if (phases < 1 || phases > 16) {
    return Status::InvalidArgument("sequential: phases must be from 1 to 16, got " + std::to_string(phases));
  }
  if (!(max_expected_moves > 0) || !std::isfinite(max_expected_moves)) {
    return Status::InvalidArgument("sequential: max_expected_moves must be a finite number > 0");
  }
  if (!(uniform_mix >= 0 && uniform_mix < 1)) {
    return Status::InvalidArgument("sequential: uniform_mix must be in [0, 1), got " + std::to_string(uniform_mix));
  }
  if (!(likelihood_floor > 0 && likelihood_floor < 1)) {
    return Status::InvalidArgument(
        "sequential: likelihood_floor must be in (0, 1) so no segment is ruled out for good, got " +
        std::to_string(likelihood_floor));
  }
  if (!(sharpness > 0) || !std::isfinite(sharpness)) {
    return Status::InvalidArgument("sequential: sharpness must be > 0, got " + std::to_string(sharpness));
  }
  return Status::Ok();
}

SequentialLocalizer::SequentialLocalizer(SequentialOptions options) : options_(options) {}

Status SequentialLocalizer::Reset(int segments) {
  Status status = options_.Check();
  if (!status.ok()) return status;
  if (segments < 1) {
    return Status::InvalidArgument("sequential: a route needs at least one segment, got " + std::to_string(segments));
  }
  belief_.assign(segments, 1.0 / segments);
  phase_belief_.assign(static_cast<std::size_t>(segments) * options_.phases, 1.0 / (segments * options_.phases));
  return Status::Ok();
}

Status SequentialLocalizer::ResetAt(int segments, int segment) {
  Status status = Reset(segments);
  if (!status.ok()) return status;
  if (segment < 0 || segment >= segments) {
    return Status::InvalidArgument("sequential: start segment " + std::to_string(segment) + " is not on the route (0-" +
                                   std::to_string(segments - 1) + ")");
  }
  std::fill(belief_.begin(), belief_.end(), 0.0);
  std::fill(phase_belief_.begin(), phase_belief_.end(), 0.0);
  belief_[segment] = 1.0;
  phase_belief_[static_cast<std::size_t>(segment) * options_.phases] = 1.0;
  return Status::Ok();
}

// Moves past either end of the route stay at that end. A move to another
// segment arrives at its first phase; a move back, at the same phase one
// segment earlier.
void SequentialLocalizer::PredictFixed(int segment, double mass) {
  const int n = segments(), k = options_.phases;
  const double total = options_.stay + options_.advance + options_.skip + options_.back;
  for (int j = 0; j < k; ++j) {
    const double m = mass * phase_belief_[static_cast<std::size_t>(segment * k + j)];
    if (m == 0) continue;
    predicted_[static_cast<std::size_t>(segment * k + j)] += m * options_.stay / total;
    predicted_[static_cast<std::size_t>(std::min(segment + 1, n - 1) * k)] += m * options_.advance / total;
    predicted_[static_cast<std::size_t>(std::min(segment + 2, n - 1) * k)] += m * options_.skip / total;
    predicted_[static_cast<std::size_t>(std::max(segment - 1, 0) * k + j)] += m * options_.back / total;
  }
}

void SequentialLocalizer::PredictTimed(int segment, double mass, double expected) {
  const int n = segments(), k = options_.phases;
  const double total = options_.stay + options_.advance + options_.skip + options_.back;
  const double back = options_.back / total;
  // Poisson(rate) phase steps, the tail beyond a few deviations lumped
  // into its last term.
  const double rate = k * std::min(expected, options_.max_expected_moves);  // infinity too
  const int most = static_cast<int>(std::ceil(rate + 4 * std::sqrt(rate))) + 1;
  poisson_.assign(static_cast<std::size_t>(most) + 1, 0.0);
  double term = std::exp(-rate), sum = 0;
  for (int d = 0; d < most; ++d) {
    poisson_[static_cast<std::size_t>(d)] = term;
    sum += term;
    term *= rate / (d + 1);
  }
  poisson_.back() = std::max(0.0, 1 - sum);
  const int last = n * k - 1;
  for (int j = 0; j < k; ++j) {
    const int from = segment * k + j;
    const double m = mass * phase_belief_[static_cast<std::size_t>(from)];
    if (m == 0) continue;
    for (int d = 0; d <= most; ++d) {
      predicted_[static_cast<std::size_t>(std::min(from + d, last))] +=
          m * (1 - back) * poisson_[static_cast<std::size_t>(d)];
    }
    predicted_[static_cast<std::size_t>(std::max(segment - 1, 0) * k + j)] += m * back;
  }
}

// L(s) per segment: from its score where scored, else as `unscored` says.
std::vector<double> SequentialLocalizer::Likelihoods(std::span<const int> candidates, std::span<const double> scores,
                                                     double max_score, UnscoredSegments unscored) const {
  const double floor = options_.likelihood_floor;
  std::vector<double> likelihood(belief_.size(), -1.0);
  double scored_sum = 0;
  int scored = 0;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const double relative = std::max(scores[i], 0.0) / max_score;
    double& l = likelihood[static_cast<std::size_t>(candidates[i])];
    if (l < 0)
      ++scored;
    else
      scored_sum -= l;  // a segment given twice counts once, with its last score
    l = floor + (1 - floor) * std::pow(relative, options_.sharpness);
    scored_sum += l;
  }
  const double outside = unscored == UnscoredSegments::kUnlikely ? floor : scored_sum / std::max(1, scored);
  for (double& l : likelihood) {
    if (l < 0) l = outside;
  }
  return likelihood;
}

SequentialUpdate SequentialLocalizer::Update(std::span<const int> candidates, std::span<const double> scores,
                                             std::span<const double> expected_moves, UnscoredSegments unscored) {
  SequentialUpdate update;
  const int n = segments();
  if (n == 0) {
    update.status = Status::FailedPrecondition("sequential: Reset() was not called");
    return update;
  }
  if (candidates.size() != scores.size()) {
    update.status = Status::InvalidArgument("sequential: " + std::to_string(candidates.size()) + " candidates but " +
                                            std::to_string(scores.size()) + " scores");
    return update;
  }
  double max_score = 0;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i] < 0 || candidates[i] >= n) {
      update.status =
          Status::InvalidArgument("sequential: segment " + std::to_string(candidates[i]) + " is not on the route");
      return update;
    }
    if (!std::isfinite(scores[i])) {
      update.status =
          Status::InvalidArgument("sequential: score of segment " + std::to_string(candidates[i]) + " is not finite");
      return update;
    }
    max_score = std::max(max_score, scores[i]);
  }

  if (!expected_moves.empty() && expected_moves.size() != static_cast<std::size_t>(n)) {
    update.status = Status::InvalidArgument("sequential: " + std::to_string(expected_moves.size()) +
                                            " expected moves for " + std::to_string(n) + " segments");
    return update;
  }
  // Predict.
  const int k = options_.phases;
  predicted_.assign(phase_belief_.size(), options_.uniform_mix / static_cast<double>(phase_belief_.size()));
  for (int s = 0; s < n; ++s) {
    const double mass = 1.0 - options_.uniform_mix;
    const double expected = expected_moves.empty() ? -1.0 : expected_moves[s];
    if (expected >= 0) {
      PredictTimed(s, mass, expected);
    } else {
      PredictFixed(s, mass);
    }
  }

  // Weigh. With no score above zero the frame says nothing: keep the
  // prediction, which lets the belief spread instead of locking on.
  if (max_score > 0) {
    const std::vector<double> likelihood = Likelihoods(candidates, scores, max_score, unscored);
    for (std::size_t i = 0; i < predicted_.size(); ++i) predicted_[i] *= likelihood[i / static_cast<std::size_t>(k)];
  }
  double sum = 0;
  for (double p : predicted_) sum += p;
  std::fill(belief_.begin(), belief_.end(), 0.0);
  for (std::size_t i = 0; i < predicted_.size(); ++i) {
    phase_belief_[i] = predicted_[i] / sum;
    belief_[i / static_cast<std::size_t>(k)] += phase_belief_[i];
  }

  for (int s = 0; s < n; ++s) {
    if (belief_[s] > update.best_probability) {
      update.best_probability = belief_[s];
      update.best_segment = s;
    }
    if (belief_[s] > 0) update.entropy -= belief_[s] * std::log2(belief_[s]);
  }
  return update;
}

}  // namespace retrace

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
  if (!(uniform_mix >= 0 && uniform_mix < 1)) {
    return Status::InvalidArgument("sequential: uniform_mix must be in [0, 1), got " +
                                   std::to_string(uniform_mix));
  }
  if (!(likelihood_floor > 0 && likelihood_floor < 1)) {
    return Status::InvalidArgument(
        "sequential: likelihood_floor must be in (0, 1) so no segment is ruled out for good, got " +
        std::to_string(likelihood_floor));
  }
  if (!(sharpness > 0) || !std::isfinite(sharpness)) {
    return Status::InvalidArgument("sequential: sharpness must be > 0, got " +
                                   std::to_string(sharpness));
  }
  return Status::Ok();
}

SequentialLocalizer::SequentialLocalizer(SequentialOptions options) : options_(options) {}

Status SequentialLocalizer::Reset(int segments) {
  Status status = options_.Check();
  if (!status.ok()) return status;
  if (segments < 1) {
    return Status::InvalidArgument("sequential: a route needs at least one segment, got " +
                                   std::to_string(segments));
  }
  belief_.assign(segments, 1.0 / segments);
  return Status::Ok();
}

Status SequentialLocalizer::ResetAt(int segments, int segment) {
  Status status = Reset(segments);
  if (!status.ok()) return status;
  if (segment < 0 || segment >= segments) {
    return Status::InvalidArgument("sequential: start segment " + std::to_string(segment) +
                                   " is not on the route (0-" + std::to_string(segments - 1) + ")");
  }
  std::fill(belief_.begin(), belief_.end(), 0.0);
  belief_[segment] = 1.0;
  return Status::Ok();
}

SequentialUpdate SequentialLocalizer::Update(std::span<const int> candidates,
                                             std::span<const double> scores) {
  SequentialUpdate update;
  const int n = segments();
  if (n == 0) {
    update.status = Status::FailedPrecondition("sequential: Reset() was not called");
    return update;
  }
  if (candidates.size() != scores.size()) {
    update.status = Status::InvalidArgument("sequential: " + std::to_string(candidates.size()) +
                                            " candidates but " + std::to_string(scores.size()) +
                                            " scores");
    return update;
  }
  double max_score = 0;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i] < 0 || candidates[i] >= n) {
      update.status = Status::InvalidArgument("sequential: segment " +
                                              std::to_string(candidates[i]) + " is not on the route");
      return update;
    }
    if (!std::isfinite(scores[i])) {
      update.status = Status::InvalidArgument("sequential: score of segment " +
                                              std::to_string(candidates[i]) + " is not finite");
      return update;
    }
    max_score = std::max(max_score, scores[i]);
  }

  // Predict. Moves past either end of the route stay at that end.
  const double total = options_.stay + options_.advance + options_.skip + options_.back;
  const double moves[4][2] = {{0, options_.stay / total},
                              {1, options_.advance / total},
                              {2, options_.skip / total},
                              {-1, options_.back / total}};
  predicted_.assign(n, options_.uniform_mix / n);
  for (int s = 0; s < n; ++s) {
    const double mass = (1.0 - options_.uniform_mix) * belief_[s];
    if (mass == 0) continue;
    for (const auto& move : moves) {
      const int to = std::clamp(s + static_cast<int>(move[0]), 0, n - 1);
      predicted_[to] += mass * move[1];
    }
  }

  // Weigh. With no score above zero the frame says nothing: keep the
  // prediction, which lets the belief spread instead of locking on.
  const double floor = options_.likelihood_floor;
  if (max_score > 0) {
    std::vector<double> likelihood(n, floor);
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      const double relative = std::max(scores[i], 0.0) / max_score;
      likelihood[candidates[i]] = floor + (1 - floor) * std::pow(relative, options_.sharpness);
    }
    for (int s = 0; s < n; ++s) predicted_[s] *= likelihood[s];
  }
  double sum = 0;
  for (double p : predicted_) sum += p;
  for (int s = 0; s < n; ++s) belief_[s] = predicted_[s] / sum;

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

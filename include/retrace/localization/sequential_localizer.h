#pragma once

#include <span>
#include <vector>

#include "retrace/core/status.h"

namespace retrace {

// Beyond the seed paper: it takes p(Seg_s) uniform (Eq. 4) on every frame,
// so one bad frame can throw the estimate to the other end of the route.
// This is a forward HMM (discrete Bayes filter) over segments whose
// observation is any method's segment scores.
struct SequentialOptions {
  // Motion model per update: the vehicle stays in its segment, advances one
  // or two, or (hover, gust, the paper's collision) falls back one. The
  // defaults suit both 20 Hz repeat, where most frames stay, and sparse
  // queries, where most advance: the observation decides between the two.
  // They are normalised to sum to 1.
  double stay = 0.45;
  double advance = 0.45;
  double skip = 0.05;
  double back = 0.05;
  // Mixed in uniformly over the whole route at every step so that a wrong
  // belief (kidnapping, a bad start) can always be overturned by evidence.
  double uniform_mix = 0.02;
  // Observation model: L(s) = floor + (1 - floor) (score(s) / max score)^sharpness
  // over the scored segments; unscored segments get `floor`. A higher
  // sharpness trusts the localizer more.
  double likelihood_floor = 0.02;
  double sharpness = 4.0;
  Status Check() const;
};

struct SequentialUpdate {
  Status status;
  int best_segment = -1;    // argmax of the posterior
  double best_probability = 0;
  double entropy = 0;       // of the posterior, bits
};

class SequentialLocalizer {
 public:
  explicit SequentialLocalizer(SequentialOptions options = {});

  // Forgets everything: a uniform belief over `segments` (unknown start).
  Status Reset(int segments);
  // Starts from a known segment (the paper's s_start when it is available).
  Status ResetAt(int segments, int segment);

  // One frame: predict with the motion model, then weigh by the scores of
  // `candidates` (segment numbers; any subset of the route).
  SequentialUpdate Update(std::span<const int> candidates, std::span<const double> scores);

  const std::vector<double>& belief() const { return belief_; }
  int segments() const { return static_cast<int>(belief_.size()); }

 private:
  SequentialOptions options_;
  std::vector<double> belief_;
  std::vector<double> predicted_;
};

}  // namespace retrace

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
  // The timed motion model (Update's expected_moves): each segment is
  // `phases` steps, so the time spent in it is Erlang-distributed (a
  // Poisson count of phase steps) rather than memoryless. One phase keeps
  // the filter's belief that a vehicle which has been in a segment for
  // twice its taught duration is no likelier to leave it than one that has
  // just arrived; a walk keyed every second frame then lags a segment
  // behind on weak evidence (docs/teach_repeat.md). More phases trust the
  // pace more: a hover or a faster repeat is then left to the observation.
  int phases = 3;
  // Expected moves are capped here (a stalled camera's long gap): beyond
  // it the observation must decide where the vehicle went.
  double max_expected_moves = 3;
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

// What the observation says about segments it did not score.
enum class UnscoredSegments {
  // likelihood_floor: the candidates are all that could be the vehicle's
  // segment (a global search, or the keyframe index's picks).
  kUnlikely,
  // The mean likelihood of the scored ones: a window around the believed
  // segment says nothing about what lies beyond it. Were those segments
  // floored, every frame would cut the predicted mass that moves on past
  // the window, and on weak evidence the belief would fall behind the
  // vehicle a little each frame until the truth left the window.
  kLikeTheScored,
};

struct SequentialUpdate {
  Status status;
  int best_segment = -1;  // argmax of the posterior
  double best_probability = 0;
  double entropy = 0;  // of the posterior, bits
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
  //
  // `expected_moves`, when given (one per segment), is how many segments
  // the vehicle is expected to move on from each segment in this update
  // (the teach clock's, SegmentTracker): Poisson(phases x expected) phase
  // steps, with `back` kept at its share. A segment whose entry is
  // negative or NaN uses the fixed stay/advance/skip split, as do all
  // segments when none are given.
  //
  // `unscored` says what the segments outside `candidates` are worth.
  SequentialUpdate Update(std::span<const int> candidates, std::span<const double> scores,
                          std::span<const double> expected_moves = {},
                          UnscoredSegments unscored = UnscoredSegments::kUnlikely);

  const std::vector<double>& belief() const { return belief_; }
  int segments() const { return static_cast<int>(belief_.size()); }

 private:
  std::vector<double> Likelihoods(std::span<const int> candidates, std::span<const double> scores, double max_score,
                                  UnscoredSegments unscored) const;
  void PredictFixed(int segment, double mass);
  void PredictTimed(int segment, double mass, double expected);

  SequentialOptions options_;
  std::vector<double> belief_;        // per segment: the sum over its phases
  std::vector<double> phase_belief_;  // segment s, phase j at s * phases + j
  std::vector<double> predicted_;     // per phase
  std::vector<double> poisson_;       // this segment's phase-step probabilities
};

}  // namespace retrace

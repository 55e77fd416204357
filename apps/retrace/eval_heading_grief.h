#pragma once

// The GRIEF figures of `retrace eval heading`: BRIEF patterns trained for
// seasonal robustness (grief_training.h), either on other images and
// scored on the evaluated pairs, or cross-validated on those pairs.

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/heading/grief_training.h"

namespace retrace::cli {

struct GriefEvaluation {
  GriefOptions options;  // generations, seed, voting and descriptor of the evaluation
  // Train each pattern of the committed ensemble of this size
  // (PatternEnsemble), score the trained ensemble with pooled votes.
  int patterns = 1;
  // Train on these pairs of same-named images, every train_step-th, their
  // shifts estimated with the committed pattern (no truth needed). Empty =
  // 2-fold cross-validation on the scored pairs instead.
  std::string train_refs, train_queries;
  int train_step = 1;
};

// Builds a TrainingPair (integral images, keypoints, the whole-image cue
// when fused) from two images of one place; dx is left for the caller.
using MakeTrainingPair = std::function<Status(const cv::Mat& ref, const cv::Mat& query, TrainingPair*)>;

// Adds "grief_transfer" (trained on train_refs) or "grief_cv" to *out,
// which must hold the committed pattern's "error_rate"; prints a summary
// line when `print`.
Status EvaluateGrief(const GriefEvaluation& evaluation, const std::vector<TrainingPair>& scored,
                     const MakeTrainingPair& make_pair, bool print, nlohmann::json* out);

}  // namespace retrace::cli

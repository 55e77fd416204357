#include "apps/retrace/eval_heading_grief.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <utility>

#include <fmt/format.h>

#include "apps/retrace/cli_support.h"

namespace retrace::cli {
namespace {

// Train on other images, score on these: nothing scored was seen.
Status TransferGrief(const GriefEvaluation& evaluation, const std::vector<TrainingPair>& scored,
                     const MakeTrainingPair& make_pair, bool print, nlohmann::json* out) {
  std::vector<std::string> train_refs, train_queries;
  Status status = ListImages(evaluation.train_refs, &train_refs);
  if (status.ok()) status = ListImages(evaluation.train_queries, &train_queries);
  if (!status.ok()) return status.WithContext("--grief-train-refs/--grief-train-queries");
  const std::size_t train_count = std::min(train_refs.size(), train_queries.size());
  GriefOptions grief = evaluation.options;
  grief.select_by_agreement = true;
  std::vector<TrainingPair> others;
  ProgressBar progress("GRIEF training pairs", static_cast<int>(train_count));
  for (std::size_t i = 0; i < train_count; i += static_cast<std::size_t>(evaluation.train_step)) {
    cv::Mat ref, query;
    status = ReadImage(train_refs[i], &ref);
    if (status.ok()) status = ReadImageAtSize(train_queries[i], ref.size(), &query);
    TrainingPair pair;
    if (status.ok()) status = make_pair(ref, query, &pair);
    if (!status.ok()) return status;
    pair.dx = EstimatePairShift(pair, DefaultBriefPattern(), grief);
    if (std::isfinite(pair.dx)) others.push_back(std::move(pair));
    for (int k = 0; k < evaluation.train_step; ++k) progress.Advance();
  }
  std::cerr << fmt::format("GRIEF: training on {} pairs of {} ({} generations)\n", others.size(), evaluation.train_refs,
                           grief.generations);
  const std::vector<GriefResult> members =
      TrainGriefEnsemble(others, PatternEnsemble(DefaultBriefPattern(), evaluation.patterns, kEnsembleSeedBase), grief);
  if (!members.front().status.ok()) return members.front().status;
  const GriefResult& trained = members.front();
  std::vector<BriefPattern> trained_patterns;
  std::vector<double> member_errors;
  for (const GriefResult& member : members) {
    trained_patterns.push_back(member.pattern);
    member_errors.push_back(HeadingErrorRate(scored, member.pattern, grief));
  }
  const double error = HeadingErrorRate(scored, trained_patterns, grief);
  (*out)["grief_transfer"] = {
      {"error_rate", error},
      {"member_error_rates", member_errors},
      {"pairs", scored.size()},
      {"train_pairs", others.size()},
      {"train_error_start", trained.error_rate_by_generation.front()},
      {"train_error_best", trained.error_rate_by_generation[trained.best_generation]},
      {"best_generation", trained.best_generation},
      {"train_right_fraction_start", trained.right_fraction_by_generation.front()},
      {"train_right_fraction_best", trained.right_fraction_by_generation[trained.best_generation]},
      {"generations", grief.generations},
      {"seed", grief.seed},
      {"error_rate_default_pattern", (*out)["error_rate"]}};
  if (print) {
    std::cout << fmt::format("grief    error rate {:5.1f} % over {} pairs (trained on {} pairs of {})\n", 100 * error,
                             scored.size(), others.size(), evaluation.train_refs);
  }
  return Status::Ok();
}

// Two-fold cross-validation: patterns trained on the even places are
// scored on the odd ones and vice versa, so no place is scored by a
// pattern that saw it.
Status CrossValidateGrief(const GriefEvaluation& evaluation, const std::vector<TrainingPair>& scored, bool print,
                          nlohmann::json* out) {
  std::vector<TrainingPair> folds[2];
  for (std::size_t i = 0; i < scored.size(); ++i) folds[i % 2].push_back(scored[i]);
  const GriefOptions& grief = evaluation.options;
  const std::vector<BriefPattern> starts =
      PatternEnsemble(DefaultBriefPattern(), evaluation.patterns, kEnsembleSeedBase);
  double held_out_wrong = 0;
  nlohmann::json fold_json = nlohmann::json::array();
  for (int f = 0; f < 2; ++f) {
    std::cerr << fmt::format("GRIEF: training on fold {} ({} pairs, {} generations)\n", f, folds[f].size(),
                             grief.generations);
    const std::vector<GriefResult> members = TrainGriefEnsemble(folds[f], starts, grief);
    if (!members.front().status.ok()) return members.front().status;
    const GriefResult& trained = members.front();
    std::vector<BriefPattern> trained_patterns;
    for (const GriefResult& member : members) trained_patterns.push_back(member.pattern);
    const double held_out = HeadingErrorRate(folds[1 - f], trained_patterns, grief);
    const double baseline = HeadingErrorRate(folds[1 - f], starts, grief);
    held_out_wrong += held_out * static_cast<double>(folds[1 - f].size());
    fold_json.push_back({{"train_error_start", trained.error_rate_by_generation.front()},
                         {"train_error_best", trained.error_rate_by_generation[trained.best_generation]},
                         {"best_generation", trained.best_generation},
                         {"held_out_error", held_out},
                         // The untrained start patterns: the committed one
                         // (and the committed ensemble's draws).
                         {"held_out_error_default_pattern", baseline}});
  }
  (*out)["grief_cv"] = {{"error_rate", held_out_wrong / static_cast<double>(scored.size())},
                        {"pairs", scored.size()},
                        {"generations", grief.generations},
                        {"seed", grief.seed},
                        {"folds", fold_json}};
  if (print) {
    std::cout << fmt::format("grief    error rate {:5.1f} % over {} pairs (2-fold cross-validated)\n",
                             100 * (*out)["grief_cv"]["error_rate"].get<double>(), scored.size());
  }
  return Status::Ok();
}

}  // namespace

Status EvaluateGrief(const GriefEvaluation& evaluation, const std::vector<TrainingPair>& scored,
                     const MakeTrainingPair& make_pair, bool print, nlohmann::json* out) {
  if (evaluation.train_refs.empty()) return CrossValidateGrief(evaluation, scored, print, out);
  return TransferGrief(evaluation, scored, make_pair, print, out);
}

}  // namespace retrace::cli

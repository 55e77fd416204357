#include "retrace/localization/match_filter.h"

#include <cmath>
#include <string>

#include <opencv2/calib3d.hpp>

namespace retrace {

Status MatchFilterOptions::Check() const {
  if (!(distance_factor > 0) || !std::isfinite(distance_factor)) {
    return Status::InvalidArgument("distance_factor must be a positive number (paper: 0.5), got " +
                                   std::to_string(distance_factor));
  }
  if (!(size_tolerance >= 0 && size_tolerance < 1)) {
    return Status::InvalidArgument("size_tolerance must be in [0, 1) (paper: 0), got " +
                                   std::to_string(size_tolerance));
  }
  if (!(ransac_reprojection_px > 0) || !std::isfinite(ransac_reprojection_px)) {
    return Status::InvalidArgument("ransac_reprojection_px must be > 0 pixels, got " +
                                   std::to_string(ransac_reprojection_px));
  }
  if (!(ransac_confidence > 0 && ransac_confidence < 1)) {
    return Status::InvalidArgument("ransac_confidence must be in (0, 1), got " + std::to_string(ransac_confidence));
  }
  if (ransac_max_iterations < 1) {
    return Status::InvalidArgument("ransac_max_iterations must be >= 1, got " + std::to_string(ransac_max_iterations));
  }
  if (ransac_min_matches < 4) {
    return Status::InvalidArgument("ransac_min_matches must be >= 4 (a homography needs 4 points), got " +
                                   std::to_string(ransac_min_matches));
  }
  return Status::Ok();
}

double FilterByDistance(const std::vector<BestTwoMatch>& nearest, double distance_factor,
                        std::vector<FilteredMatch>* kept) {
  kept->clear();
  double sum = 0;
  int count = 0;
  for (const BestTwoMatch& m : nearest) {
    if (m.best_train < 0) continue;
    sum += m.best_distance;
    ++count;
  }
  if (count == 0) return 0;
  const double mean = sum / count;
  const double limit = distance_factor * mean;
  for (int q = 0; q < static_cast<int>(nearest.size()); ++q) {
    const BestTwoMatch& m = nearest[q];
    // The paper removes matches with distance > 0.5 x mean, so equality stays.
    if (m.best_train >= 0 && m.best_distance <= limit) {
      kept->push_back({q, m.best_train, m.best_distance});
    }
  }
  return mean;
}

void FilterBySize(const FeatureSet& current, const FeatureSet& reference, SegmentEnd end, double size_tolerance,
                  std::vector<FilteredMatch>* matches) {
  if (end == SegmentEnd::kAny) return;
  const double grow = 1.0 - size_tolerance;
  const double shrink = 1.0 + size_tolerance;
  std::erase_if(*matches, [&](const FilteredMatch& m) {
    const double current_size = current.keypoints[m.current].size;
    const double reference_size = reference.keypoints[m.reference].size;
    return end == SegmentEnd::kStart ? current_size < grow * reference_size : current_size > shrink * reference_size;
  });
}

bool FilterByHomography(const FeatureSet& current, const FeatureSet& reference, const MatchFilterOptions& options,
                        std::vector<FilteredMatch>* matches) {
  if (static_cast<int>(matches->size()) < options.ransac_min_matches) {
    matches->clear();
    return false;
  }
  std::vector<cv::Point2f> current_points;
  std::vector<cv::Point2f> reference_points;
  current_points.reserve(matches->size());
  reference_points.reserve(matches->size());
  for (const FilteredMatch& m : *matches) {
    const Keypoint& c = current.keypoints[m.current];
    const Keypoint& r = reference.keypoints[m.reference];
    current_points.emplace_back(c.x, c.y);
    reference_points.emplace_back(r.x, r.y);
  }
  // USAC configured as textbook RANSAC: uniform samples, inlier count as the
  // score, no local optimisation. Unlike cv::RANSAC it takes our seed.
  cv::UsacParams params;
  params.confidence = options.ransac_confidence;
  params.isParallel = false;
  params.loMethod = cv::LOCAL_OPTIM_NULL;
  params.maxIterations = options.ransac_max_iterations;
  params.randomGeneratorState = options.ransac_seed;
  params.sampler = cv::SAMPLING_UNIFORM;
  params.score = cv::SCORE_METHOD_RANSAC;
  params.threshold = options.ransac_reprojection_px;
  std::vector<std::uint8_t> inlier;
  cv::Mat homography;
  try {
    homography = cv::findHomography(reference_points, current_points, inlier, params);
  } catch (const cv::Exception&) {
    // Degenerate configurations (all points collinear) make USAC throw in
    // some OpenCV versions; that is "no homography", not an error.
    homography.release();
  }
  if (homography.empty() || inlier.size() != matches->size()) {
    matches->clear();
    return false;
  }
  std::size_t kept = 0;
  for (std::size_t i = 0; i < matches->size(); ++i) {
    if (inlier[i]) (*matches)[kept++] = (*matches)[i];
  }
  matches->resize(kept);
  return true;
}

MatchFilterStats FilterMatches(const FeatureSet& current, const FeatureSet& reference,
                               const std::vector<BestTwoMatch>& nearest, SegmentEnd end,
                               const MatchFilterOptions& options, std::vector<FilteredMatch>* out) {
  MatchFilterStats stats;
  out->clear();
  stats.status = options.Check();
  if (!stats.status.ok()) return stats;
  if (nearest.size() != current.size()) {
    stats.status =
        Status::InvalidArgument("match filter: " + std::to_string(nearest.size()) + " nearest-neighbour results for " +
                                std::to_string(current.size()) + " current features");
    return stats;
  }
  for (const BestTwoMatch& m : nearest) {
    if (m.best_train >= static_cast<int>(reference.size())) {
      stats.status = Status::InvalidArgument("match filter: a match points past the " +
                                             std::to_string(reference.size()) + " reference features");
      return stats;
    }
    if (m.best_train >= 0) ++stats.candidates;
  }
  stats.mean_distance = FilterByDistance(nearest, options.distance_factor, out);
  stats.after_distance = static_cast<int>(out->size());
  FilterBySize(current, reference, end, options.size_tolerance, out);
  stats.after_size = static_cast<int>(out->size());
  if (options.use_ransac) {
    stats.homography_found = FilterByHomography(current, reference, options, out);
  }
  stats.after_ransac = static_cast<int>(out->size());
  return stats;
}

}  // namespace retrace

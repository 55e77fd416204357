#include "retrace/control/lateral_offset.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace retrace {
namespace {

LateralOffsetEstimate& Because(LateralOffsetEstimate& estimate, LateralRefusal why) {
  estimate.refusal = why;
  return estimate;
}

struct GroundPoint {
  double x, z;     // in the keyframe's frame: right, forward (metres)
  double bearing;  // seen now, radians, + = right
};

double Predicted(const GroundPoint& p, const cv::Vec3d& q) {  // q = (psi, d, a)
  return std::atan2(p.x - q[1], p.z + q[2]) - q[0];
}

// Gauss-Newton for (psi, d, a) over the points whose `keep` is set.
bool Fit(const std::vector<GroundPoint>& points, const std::vector<bool>& keep, cv::Vec3d* q) {
  *q = cv::Vec3d(0, 0, 0);
  for (int iteration = 0; iteration < 6; ++iteration) {
    cv::Matx33d a = cv::Matx33d::zeros();
    cv::Vec3d v(0, 0, 0);
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (!keep[i]) continue;
      const GroundPoint& p = points[i];
      const double dx = p.x - (*q)[1], dz = p.z + (*q)[2], r2 = dx * dx + dz * dz;
      const cv::Vec3d j(-1, -dz / r2, -dx / r2);
      a += j * j.t();
      v += (p.bearing - Predicted(p, *q)) * j;
    }
    cv::Mat step;
    if (!cv::solve(cv::Mat(a), cv::Mat(v), step, cv::DECOMP_LU)) return false;  // LU: false when singular
    *q += cv::Vec3d(step.at<double>(0), step.at<double>(1), step.at<double>(2));
    if (!std::isfinite((*q)[1]) || std::abs((*q)[2]) > 50) return false;
  }
  return true;
}

}  // namespace

const char* LateralCueName(LateralCue cue) {
  switch (cue) {
    case LateralCue::kGroundPlane: return "ground-plane";
    case LateralCue::kEpipole: return "epipole";
  }
  return "unknown";
}

const char* LateralRefusalName(LateralRefusal refusal) {
  switch (refusal) {
    case LateralRefusal::kNone: return "none";
    case LateralRefusal::kNotJudged: return "not-judged";
    case LateralRefusal::kFewMatches: return "few-matches";
    case LateralRefusal::kNoModel: return "no-model";
    case LateralRefusal::kFewInliers: return "few-inliers";
    case LateralRefusal::kFewNearPoints: return "few-near-points";
    case LateralRefusal::kKeyframeBehind: return "keyframe-behind";
    case LateralRefusal::kBeyondLargest: return "beyond-largest";
  }
  return "unknown";
}

Status LateralOffsetOptions::Check() const {
  if (!(below_centre >= 0 && below_centre < 0.5)) {
    return Status::InvalidArgument("lateral offset: below_centre must be in [0, 0.5)");
  }
  if (min_points < 4) return Status::InvalidArgument("lateral offset: min_points must be >= 4 (three unknowns)");
  if (!(epipole_ransac_px > 0) || !(min_parallax_px >= 0) || !(epipole_gain >= 0) || !(max_offset_ratio > 0) ||
      !std::isfinite(epipole_ransac_px + min_parallax_px + epipole_gain + max_offset_ratio)) {
    return Status::InvalidArgument(
        "lateral offset: epipole_ransac_px > 0, min_parallax_px >= 0, epipole_gain >= 0, max_offset_ratio > 0, "
        "all finite");
  }
  if (epipole_max_draws < 1 || !(epipole_min_inlier_share >= 0 && epipole_min_inlier_share <= 1)) {
    return Status::InvalidArgument("lateral offset: epipole_max_draws >= 1, epipole_min_inlier_share in [0, 1]");
  }
  if (cue != LateralCue::kGroundPlane && cue != LateralCue::kEpipole) {
    return Status::InvalidArgument("lateral offset: unknown cue");
  }
  if (!(max_offset_m > 0) || !(gain_per_s >= 0) || !(max_speed_mps >= 0) || !std::isfinite(max_offset_m) ||
      !std::isfinite(gain_per_s) || !std::isfinite(max_speed_mps)) {
    return Status::InvalidArgument("lateral offset: max_offset_m > 0, gain and speed >= 0, all finite");
  }
  return Status::Ok();
}

LateralOffsetEstimate EstimateLateralOffset(const FeatureSet& current, const FeatureSet& keyframe,
                                            const std::vector<FilteredMatch>& matches, double height_m, double focal_px,
                                            const LateralOffsetOptions& options) {
  LateralOffsetEstimate estimate;
  if (!options.enabled || !(height_m > 0.1) || !(focal_px > 1) || keyframe.image_width <= 0 ||
      keyframe.image_height <= 0) {
    return Because(estimate, LateralRefusal::kNotJudged);
  }
  const double cx = 0.5 * (keyframe.image_width - 1), cy = 0.5 * (keyframe.image_height - 1);
  const double least_row = std::max(1.0, options.below_centre * keyframe.image_height);
  std::vector<GroundPoint> points;
  for (const FilteredMatch& m : matches) {
    const Keypoint& k = keyframe.keypoints[static_cast<std::size_t>(m.reference)];
    const Keypoint& c = current.keypoints[static_cast<std::size_t>(m.current)];
    if (k.y - cy < least_row) continue;
    const double z = focal_px * height_m / (k.y - cy);
    points.push_back({z * (k.x - cx) / focal_px, z, std::atan((c.x - cx) / focal_px)});
  }
  estimate.ground_points = static_cast<int>(points.size());
  if (estimate.ground_points < options.min_points) return Because(estimate, LateralRefusal::kFewMatches);
  std::vector<bool> keep(points.size(), true);
  cv::Vec3d q;
  if (!Fit(points, keep, &q)) return Because(estimate, LateralRefusal::kNoModel);
  // Leave out what the first fit explains worst (mismatches, moving
  // things): beyond three times the residuals' robust spread, and at least
  // 2 px (keypoint rounding).
  std::vector<double> magnitudes;
  for (const GroundPoint& p : points) magnitudes.push_back(std::abs(p.bearing - Predicted(p, q)));
  std::vector<double> sorted = magnitudes;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  const double limit = std::max(2.0 / focal_px, 3 * 1.4826 * sorted[sorted.size() / 2]);
  int kept = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    keep[i] = magnitudes[i] <= limit;
    kept += keep[i] ? 1 : 0;
  }
  estimate.points = kept;
  if (kept < options.min_points) return Because(estimate, LateralRefusal::kFewInliers);
  if (!Fit(points, keep, &q)) return Because(estimate, LateralRefusal::kNoModel);
  double squares = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (keep[i]) squares += std::pow(points[i].bearing - Predicted(points[i], q), 2);
  }
  estimate.heading_deg = q[0] * 180 / M_PI;
  estimate.offset_m = q[1];
  estimate.short_m = q[2];
  estimate.points = kept;
  estimate.residual_px = focal_px * std::sqrt(squares / kept);
  estimate.valid = std::abs(estimate.offset_m) <= options.max_offset_m;
  return Because(estimate, estimate.valid ? LateralRefusal::kNone : LateralRefusal::kBeyondLargest);
}

namespace {

// The inliers' angles between where the keyframe saw a point and where it
// is seen now once the rotation is taken out, in pixels at the centre:
// what the translation moved each one.
std::vector<double> ParallaxPx(const std::vector<cv::Point2d>& key, const std::vector<cv::Point2d>& now,
                               const cv::Mat& inliers, const cv::Matx33d& rotation, const cv::Matx33d& camera) {
  const cv::Matx33d inverse = camera.inv();
  std::vector<double> parallax;
  for (std::size_t i = 0; i < key.size(); ++i) {
    if (inliers.at<std::uint8_t>(static_cast<int>(i)) == 0) continue;
    const cv::Vec3d seen = cv::normalize(cv::Vec3d(inverse * cv::Vec3d(key[i].x, key[i].y, 1)));
    const cv::Vec3d back = cv::normalize(cv::Vec3d(rotation.t() * (inverse * cv::Vec3d(now[i].x, now[i].y, 1))));
    parallax.push_back(camera(0, 0) * std::acos(std::clamp(seen.dot(back), -1.0, 1.0)));
  }
  return parallax;
}

}  // namespace

LateralOffsetEstimate EstimateOffsetByEpipole(const FeatureSet& current, const FeatureSet& keyframe,
                                              const std::vector<FilteredMatch>& matches, double focal_px,
                                              const LateralOffsetOptions& options) {
  LateralOffsetEstimate estimate;
  estimate.cue = LateralCue::kEpipole;
  if (!options.enabled || !(focal_px > 1) || keyframe.image_width <= 0 || keyframe.image_height <= 0) {
    return Because(estimate, LateralRefusal::kNotJudged);
  }
  if (static_cast<int>(matches.size()) < std::max(options.min_points, 5)) {
    return Because(estimate, LateralRefusal::kFewMatches);
  }
  std::vector<cv::Point2d> key, now;
  for (const FilteredMatch& m : matches) {
    const Keypoint& k = keyframe.keypoints[static_cast<std::size_t>(m.reference)];
    const Keypoint& c = current.keypoints[static_cast<std::size_t>(m.current)];
    key.emplace_back(k.x, k.y);
    now.emplace_back(c.x, c.y);
  }
  const cv::Matx33d camera(focal_px, 0, 0.5 * (keyframe.image_width - 1), 0, focal_px,
                           0.5 * (keyframe.image_height - 1), 0, 0, 1);
  cv::Mat inliers, rotation, translation;
  try {
    // OpenCV's RANSAC draws from a fixed seed, so a frame gives one answer.
    const cv::Mat essential = cv::findEssentialMat(key, now, camera, cv::RANSAC, 0.999, options.epipole_ransac_px,
                                                   options.epipole_max_draws, inliers);
    if (essential.rows < 3 || essential.cols != 3) return Because(estimate, LateralRefusal::kNoModel);
    estimate.points = cv::countNonZero(inliers);
    if (estimate.points < options.epipole_min_inlier_share * static_cast<double>(matches.size())) {
      return Because(estimate, LateralRefusal::kFewInliers);
    }
    // recoverPose counts the points in front of both cameras and nearer
    // than 50 baselines (the rest are at infinity for it): at least
    // min_points.
    cv::Mat in_front = inliers.clone();
    if (cv::recoverPose(essential.rowRange(0, 3), key, now, camera, rotation, translation, in_front) <
        options.min_points) {
      return Because(estimate, LateralRefusal::kFewNearPoints);
    }
  } catch (const cv::Exception&) {
    // A degenerate set (every point on one line, or one place) is "no
    // direction", as for the homography (localization/match_filter.cc).
    return LateralOffsetEstimate{.cue = LateralCue::kEpipole, .refusal = LateralRefusal::kNoModel};
  }
  // now = R key + t: the vehicle sits at -R^T t in the keyframe's frame
  // (x right, y down, z forward), at an unknown scale.
  const cv::Matx33d r(rotation);
  const cv::Vec3d place = -(r.t() * cv::Vec3d(translation));
  const std::vector<double> parallax = ParallaxPx(key, now, inliers, r, camera);
  estimate.parallax_points = static_cast<int>(
      std::count_if(parallax.begin(), parallax.end(), [&](double p) { return p >= options.min_parallax_px; }));
  estimate.heading_deg = std::atan2(-r(0, 2), r(2, 2)) * 180 / M_PI;  // + = turned right
  if (estimate.parallax_points < options.min_points) return Because(estimate, LateralRefusal::kFewNearPoints);
  if (!(place[2] < 0)) return Because(estimate, LateralRefusal::kKeyframeBehind);
  estimate.offset_ratio = place[0] / -place[2];
  estimate.valid = std::abs(estimate.offset_ratio) <= options.max_offset_ratio;
  return Because(estimate, estimate.valid ? LateralRefusal::kNone : LateralRefusal::kBeyondLargest);
}

double LateralSpeed(const LateralOffsetEstimate& estimate, const LateralOffsetOptions& options, double forward_mps) {
  if (!options.enabled || !estimate.valid) return 0;
  const double wanted = estimate.cue == LateralCue::kEpipole
                            ? -options.epipole_gain * std::max(forward_mps, 0.0) * estimate.offset_ratio
                            : -options.gain_per_s * estimate.offset_m;
  return std::clamp(wanted, -options.max_speed_mps, options.max_speed_mps);
}

}  // namespace retrace

#include "retrace/control/funnel_lane.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace retrace {
namespace {

constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;

bool InUnitInterval(double v) { return v >= 0 && v <= 1; }

}  // namespace

Status FunnelLaneOptions::Check() const {
  if (!InUnitInterval(eta1) || !InUnitInterval(eta2)) {
    return Status::InvalidArgument("funnel lane: eta1 and eta2 must be in [0, 1] (paper: 0.5), got " +
                                   std::to_string(eta1) + ", " + std::to_string(eta2));
  }
  if (!(gamma1_deg_per_px >= 0) || !(gamma2_m_per_px >= 0) || !std::isfinite(gamma1_deg_per_px) ||
      !std::isfinite(gamma2_m_per_px)) {
    return Status::InvalidArgument("funnel lane: gamma1 and gamma2 must be >= 0 (0 = derive)");
  }
  if (!(diagonal_fov_deg > 0 && diagonal_fov_deg < 180)) {
    return Status::InvalidArgument("funnel lane: diagonal_fov_deg must be in (0, 180), got " +
                                   std::to_string(diagonal_fov_deg));
  }
  if (!(nominal_depth_m > 0) || !std::isfinite(nominal_depth_m)) {
    return Status::InvalidArgument("funnel lane: nominal_depth_m must be > 0");
  }
  return Status::Ok();
}

double FunnelSignedDistance(double u_current, double u_destination) {
  return (u_current - u_destination) / std::numbers::sqrt2;  // Eq. 12, 15
}

double FunnelFeatureTerm(double u_current, double u_destination, double gamma) {
  const double f = FunnelSignedDistance(u_current, u_destination);
  if (u_current > 0 && u_current > u_destination) return gamma * std::min(u_current, f);  // Eq. 13
  if (u_current < 0 && u_current < u_destination) return gamma * std::max(u_current, f);
  return 0;
}

double BlendHeadingDegrees(double heading_now_deg, double visual_correction_deg, double psi0_deg, double eta1) {
  // Eq. 14 on the circle, relative to the current heading.
  const double visual_target = heading_now_deg + visual_correction_deg;
  return WrapDegrees360(heading_now_deg + eta1 * AngleDifferenceDegrees(visual_target, heading_now_deg) +
                        (1 - eta1) * AngleDifferenceDegrees(psi0_deg, heading_now_deg));
}

FunnelLaneController::FunnelLaneController(FunnelLaneOptions options) : options_(options) {}

double FunnelLaneController::Gamma1(int width, int height) const {
  if (options_.gamma1_deg_per_px > 0) return options_.gamma1_deg_per_px;
  return options_.diagonal_fov_deg / std::hypot(width, height);
}

double FunnelLaneController::FocalLengthPx(int width, int height) const {
  return 1 / std::tan(Gamma1(width, height) / kDegreesPerRadian);
}

double FunnelLaneController::Gamma2(int width, int height) const {
  if (options_.gamma2_m_per_px > 0) return options_.gamma2_m_per_px;
  return options_.nominal_depth_m * std::tan(Gamma1(width, height) / kDegreesPerRadian);
}

FunnelLaneCommand FunnelLaneController::Compute(const FeatureSet& current, const FeatureSet& destination,
                                                std::span<const FilteredMatch> matches, double heading_now_deg,
                                                double height_now_m, double psi0_deg, double z0_m) const {
  FunnelLaneCommand command;
  command.status = options_.Check();
  if (!command.status.ok()) return command;
  for (double v : {heading_now_deg, height_now_m, psi0_deg, z0_m}) {
    if (!std::isfinite(v)) {
      command.status =
          Status::InvalidArgument("funnel lane: heading/height telemetry or the taught psi0/Z0 is not a finite number");
      return command;
    }
  }
  if (current.image_width != destination.image_width || current.image_height != destination.image_height) {
    command.status = Status::InvalidArgument("funnel lane: current and destination images differ in size");
    return command;
  }
  const double cx = 0.5 * (current.image_width - 1);
  const double cy = 0.5 * (current.image_height - 1);
  const double gamma1 = Gamma1(current.image_width, current.image_height);
  const double gamma2 = Gamma2(current.image_width, current.image_height);
  double heading_sum = 0, height_sum = 0;
  for (const FilteredMatch& m : matches) {
    if (m.current < 0 || m.current >= static_cast<int>(current.size()) || m.reference < 0 ||
        m.reference >= static_cast<int>(destination.size())) {
      command.status = Status::InvalidArgument("funnel lane: a match points past the features");
      return command;
    }
    const Keypoint& c = current.keypoints[m.current];
    const Keypoint& e = destination.keypoints[m.reference];
    const double heading_term = FunnelFeatureTerm(c.x - cx, e.x - cx, gamma1);
    const double height_term = FunnelFeatureTerm(cy - c.y, cy - e.y, gamma2);  // u_Y up
    heading_sum += heading_term;
    height_sum += height_term;
    command.heading_votes += heading_term != 0 ? 1 : 0;
    command.height_votes += height_term != 0 ? 1 : 0;
  }
  command.features = static_cast<int>(matches.size());
  if (command.features > 0) {
    command.visual_heading_correction_deg = heading_sum / command.features;
    command.visual_height_correction_m = height_sum / command.features;
  }
  const double eta1 = command.features > 0 ? options_.eta1 : 0.0;
  const double eta2 = command.features > 0 ? options_.eta2 : 0.0;
  command.desired_heading_deg =
      BlendHeadingDegrees(heading_now_deg, command.visual_heading_correction_deg, psi0_deg, eta1);
  // Eq. 17.
  command.desired_height_m = eta2 * (height_now_m + command.visual_height_correction_m) + (1 - eta2) * z0_m;
  return command;
}

}  // namespace retrace

// What a ROS node may tune of the Navigator, from its private parameters.
// Valid C++17: ROS 1's message headers do not compile as C++20, so the node
// cannot include NavigatorOptions (C++20); navigator_tuning.cc, a C++20 file
// with no ROS header, turns this into them.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "retrace/core/status.h"
#include "retrace/navigator/navigator.h"

namespace retrace::ros_adapter {

// Unset = the library's documented default (RepeatOptions,
// FunnelLaneOptions, TeachOptions, VelocityGains, FrameNormalizerOptions).
struct NavigatorTuning {
  std::optional<double> cruise_speed_mps;
  std::optional<double> eta1, eta2;
  std::optional<double> min_match_fraction;
  std::optional<double> yaw_gain_per_s, climb_gain_per_s;
  // How a camera of another size than the route's is fitted:
  // "match-width", "match-height" or "stretch" (FrameFit).
  std::optional<std::string> frame_fit;
  std::optional<double> max_telemetry_age_s;
  std::optional<double> hover_when_lost_s;
};

// The navigator these settings make, or why they cannot make one (*status).
std::unique_ptr<Navigator> MakeNavigator(const NavigatorTuning& tuning, Status* status);

}  // namespace retrace::ros_adapter

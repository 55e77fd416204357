#include "ros/src/navigator_tuning.h"

#include "retrace/navigator/navigator_options.h"

namespace retrace::ros_adapter {

std::unique_ptr<Navigator> MakeNavigator(const NavigatorTuning& tuning, Status* status) {
  NavigatorOptions options;
  if (tuning.cruise_speed_mps) options.repeat.speed.cruise_speed_mps = *tuning.cruise_speed_mps;
  if (tuning.eta1) options.repeat.control.eta1 = *tuning.eta1;
  if (tuning.eta2) options.repeat.control.eta2 = *tuning.eta2;
  if (tuning.min_match_fraction) options.teach.min_match_fraction = *tuning.min_match_fraction;
  if (tuning.yaw_gain_per_s) options.gains.yaw_per_s = *tuning.yaw_gain_per_s;
  if (tuning.climb_gain_per_s) options.gains.climb_per_s = *tuning.climb_gain_per_s;
  if (tuning.max_telemetry_age_s) options.max_telemetry_age_s = *tuning.max_telemetry_age_s;
  if (tuning.hover_when_lost_s) options.hover_when_lost_s = *tuning.hover_when_lost_s;
  if (tuning.frame_fit && !ParseFrameFit(tuning.frame_fit->c_str(), &options.frames.fit)) {
    *status = Status::InvalidArgument("~frame_fit must be 'match-width', 'match-height' or 'stretch', not '" +
                                      *tuning.frame_fit + "'");
    return nullptr;
  }
  *status = options.Check();
  if (!status->ok()) return nullptr;
  return std::make_unique<Navigator>(options);
}

}  // namespace retrace::ros_adapter

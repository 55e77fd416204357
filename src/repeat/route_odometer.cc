#include "retrace/repeat/route_odometer.h"

#include <cmath>

namespace retrace {

RouteOdometer::RouteOdometer(const std::vector<double>& segment_seconds)
    : seconds_to_end_(segment_seconds.size() + 1, 0.0) {
  for (std::size_t s = segment_seconds.size(); s-- > 0;) {
    const double seconds = segment_seconds[s] > 0 && std::isfinite(segment_seconds[s]) ? segment_seconds[s] : 0;
    seconds_to_end_[s] = seconds_to_end_[s + 1] + seconds;
  }
}

void RouteOdometer::Reset() {
  fix_ = -1;
  flown_s_ = 0;
}

void RouteOdometer::Fly(double teacher_seconds) {
  if (teacher_seconds > 0 && std::isfinite(teacher_seconds)) flown_s_ += teacher_seconds;
}

void RouteOdometer::FixAt(int keyframe) {
  if (keyframe < 0 || keyframe >= static_cast<int>(seconds_to_end_.size())) return;
  if (fix_ >= 0 && keyframe <= fix_) return;
  fix_ = keyframe;
  flown_s_ = 0;
}

RouteOdometerReading RouteOdometer::reading() const {
  if (fix_ < 0) return {};
  return {fix_, flown_s_, seconds_to_end_[static_cast<std::size_t>(fix_)]};
}

}  // namespace retrace

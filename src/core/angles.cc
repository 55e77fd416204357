#include "retrace/core/angles.h"

#include <cmath>

namespace retrace {

double WrapDegrees360(double degrees) {
  double wrapped = std::fmod(degrees, 360.0);
  if (wrapped < 0) wrapped += 360.0;
  return wrapped >= 360.0 ? 0.0 : wrapped;
}

double AngleDifferenceDegrees(double to, double from) {
  double d = std::fmod(to - from, 360.0);
  if (d > 180) d -= 360;
  if (d <= -180) d += 360;
  return d;
}

double CircularMeanDegrees(double a, double b) { return WrapDegrees360(b + 0.5 * AngleDifferenceDegrees(a, b)); }

}  // namespace retrace

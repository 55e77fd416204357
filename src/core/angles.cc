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

void BodyToEastNorth(double heading_deg, double ahead, double right, double* east, double* north) {
  const double psi = heading_deg * M_PI / 180;
  *east = ahead * std::sin(psi) + right * std::cos(psi);
  *north = ahead * std::cos(psi) - right * std::sin(psi);
}

void EastNorthToBody(double heading_deg, double east, double north, double* ahead, double* right) {
  const double psi = heading_deg * M_PI / 180;
  *ahead = east * std::sin(psi) + north * std::cos(psi);
  *right = east * std::cos(psi) - north * std::sin(psi);
}

}  // namespace retrace

#pragma once

namespace retrace {

// Angle helpers in compass degrees (clockwise seen from above, as a
// magnetometer reports). Valid C++17.
double WrapDegrees360(double degrees);                  // to [0, 360)
double AngleDifferenceDegrees(double to, double from);  // to - from in (-180, 180]
double CircularMeanDegrees(double a, double b);         // the mean on the circle

}  // namespace retrace

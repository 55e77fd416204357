#pragma once

namespace retrace {

// Angle helpers in compass degrees (clockwise seen from above, as a
// magnetometer reports). Valid C++17.
double WrapDegrees360(double degrees);                  // to [0, 360)
double AngleDifferenceDegrees(double to, double from);  // to - from in (-180, 180]
double CircularMeanDegrees(double a, double b);         // the mean on the circle

// A horizontal vector in the body's axes (ahead, right) in the world's
// (east, north) for a compass heading, and back: ahead is (sin, cos) of
// the heading, right is (cos, -sin).
void BodyToEastNorth(double heading_deg, double ahead, double right, double* east, double* north);
void EastNorthToBody(double heading_deg, double east, double north, double* ahead, double* right);

}  // namespace retrace

#pragma once

#include <vector>

#include "retrace/features/integral_image.h"
#include "retrace/features/keypoint.h"

namespace retrace::internal {

// Assigns each keypoint the dominant orientation of SURF (Bay et al. 2008,
// Section 4.1): Haar responses of side 4s sampled at step s within radius 6s,
// Gaussian-weighted (sigma 2.5 s), summed in a sliding 60-degree window
// moved by 5 degrees; the longest summed vector gives the angle. s is the
// keypoint's scale, 1.2 * size / 9.
void AssignSurfOrientations(const IntegralImage& integral, std::vector<Keypoint>* keypoints);

}  // namespace retrace::internal

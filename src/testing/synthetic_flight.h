#pragma once

// Real image texture, simulated motion: a "flight" towards a photograph by
// zooming into it step by step (forward motion makes features grow, as in
// the paper's Fig. 3), optionally offset sideways. Used by the teach and
// repeat tests, which need real pixels for the feature engine.

#include <opencv2/core/mat.hpp>

namespace retrace::testing {

// Frame `i` of a flight into `scene`: the centred crop of 1 / (1 + zoom_step i)
// of the scene, shifted by (dx, dy) scene pixels, resized to `size`.
cv::Mat FlightFrame(const cv::Mat& scene, int i, cv::Size size, double zoom_step = 0.02, double dx = 0, double dy = 0);

}  // namespace retrace::testing

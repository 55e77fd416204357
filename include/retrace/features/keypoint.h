#pragma once

#include <array>
#include <cstdint>

namespace retrace {

// A Fast-Hessian (SURF) interest point. Conventions follow OpenCV's SURF so
// that sizes and responses compare like with like across implementations.
struct Keypoint {
  // Position in pixels, origin at the centre of the top-left pixel.
  float x = 0;
  float y = 0;
  // Side of the box filter that fired, interpolated across scale: 9, 15, 21,
  // 27 ... in the first octave, doubled each octave. The paper's feature-size
  // relation (Algorithm 2) compares these.
  float size = 0;
  // Determinant of the approximated Hessian at the maximum (before
  // interpolation); larger means more distinctive.
  float response = 0;
  // Octave that found the point, 0 = full resolution.
  int octave = 0;
  // Sign of the Laplacian (trace of the Hessian): +1 dark blob on bright
  // ground ... -1 the reverse, 0 degenerate. Points of opposite sign never
  // describe the same structure.
  int laplacian = 0;
  // Dominant orientation in degrees [0, 360), measured from +x towards +y
  // in image coordinates (clockwise on screen, OpenCV's convention); -1 when
  // detected upright.
  float angle = -1;
};

// A BRIEF-32 binary descriptor: 256 intensity comparisons, bit k of byte k/8
// (most significant bit first) is test k.
inline constexpr int kBriefBytes = 32;
using Descriptor = std::array<std::uint8_t, kBriefBytes>;

}  // namespace retrace

#pragma once

#include <array>
#include <cstdint>

namespace retrace::internal {

// One BRIEF intensity test: bit = smoothed(p1) < smoothed(p2), with p1, p2
// offsets from the keypoint in pixels.
struct BriefTest {
  std::int8_t x1, y1, x2, y2;
};

inline constexpr int kBriefTests = 256;
// Largest |offset| of any test point; with the 9x9 smoothing box it sets
// how far from the border a keypoint must be.
inline constexpr int kBriefPatternRadius = 23;

// The fixed test pattern (tools/generate_brief_pattern.py).
extern const std::array<BriefTest, kBriefTests> kBriefPattern;

}  // namespace retrace::internal

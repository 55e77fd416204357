#pragma once

#include <cstdint>
#include <vector>

namespace retrace::internal {

// The brightness a repeat compares a keyframe's frames with
// (KeyframeRecord::mean_intensity): the mean grey level of its stored
// thumbnail, the picture `retrace inspect` shows. Teach writes it (falling
// back to the frame's own mean), and a schema-1 route, which stores none,
// gets it at load. False, *mean untouched, without a thumbnail that decodes
// within `max_pixels` (the route's camera size: a thumbnail is never
// larger, and a header saying otherwise is damage, not decoded).
// *ground is its GroundIntensity (core/image.h), likewise.
bool ThumbnailBrightness(const std::vector<std::uint8_t>& jpeg, std::int64_t max_pixels, double* mean, double* ground);

}  // namespace retrace::internal

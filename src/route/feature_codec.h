#pragma once

// The byte layout of one keyframe's features inside a route file. 8 bytes
// per upright keypoint plus its 32-byte descriptor, so a 1000-feature
// keyframe takes 40 KB:
//   "RTF1" | u32 count | u16 width | u16 height | u8 flags | 3 x u8 0
//   count x { u16 x*16 | u16 y*16 | u16 size*16 | u8 8*log2(response) |
//             u8 octave (bits 0-2), Laplacian sign (bits 3-4: 0, 1 = +1, 2 = -1) }
//   if flags & 1: count x u16 angle in 1/100 degree (0xFFFF = upright)
//   count x 32 bytes BRIEF descriptor
// little-endian. Positions and sizes keep 1/16 px, responses 9 % (they only
// rank features); angles 0.01 degree.

#include <cstdint>
#include <span>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"

namespace retrace::internal {

// Keypoints outside what the layout holds (negative or >= 4096 px, NaN)
// are an InvalidArgument, never silently clipped.
Status EncodeFeatures(const FeatureSet& features, std::vector<std::uint8_t>* bytes);

// Every length and field is checked: truncated or forged bytes give
// CorruptData, never a crash or an out-of-bounds read.
Status DecodeFeatures(std::span<const std::uint8_t> bytes, FeatureSet* features);

}  // namespace retrace::internal

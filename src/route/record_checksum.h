#pragma once

// Checksums of route records (schema 4): XXH3-64 (xxHash, Debian's
// libxxhash) of each stored part, seeded with what the part is and which
// keyframe it belongs to, so that a damaged byte and a record moved to
// another row or column are both caught. SQLite checks its own pages only
// where it must parse them; a flipped byte inside a feature blob or a REAL
// would otherwise read back as another, valid-looking keyframe.

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>

namespace retrace::internal {

// Which part of a route a checksum covers: part of every seed, so equal
// bytes in two columns never share a checksum.
enum class RoutePart : std::uint32_t {
  kHeader = 1,
  kKeyframeFields = 2,  // timestamp, heading, altitude, mean intensity (and ground intensity, schema 5)
  kFeatures = 3,
  kThumbnail = 4,
  kHeadingCue = 5,
  kKeyframeIndex = 6,
};

// SQLite's INTEGER is signed 64-bit: checksums are stored as that.
using RouteChecksum = std::int64_t;

RouteChecksum ChecksumBytes(RoutePart part, std::int64_t keyframe, std::span<const std::uint8_t> bytes);

// The fields of keyframe `keyframe`, as their IEEE-754 bit patterns;
// ground_intensity only in a route of schema 5 or later, which stores it.
RouteChecksum ChecksumKeyframeFields(std::int64_t keyframe, double timestamp, double heading_deg, double altitude_m,
                                     double mean_intensity, std::optional<double> ground_intensity);

// The route header: every key and value but `skip_key` (where the header
// stores this checksum), in key order.
RouteChecksum ChecksumHeader(const std::map<std::string, std::string>& meta, const std::string& skip_key);

// The keyframe index row.
RouteChecksum ChecksumIndex(std::int64_t keyframes, const std::string& options,
                            std::span<const std::uint8_t> vocabulary, std::span<const std::uint8_t> words);

}  // namespace retrace::internal

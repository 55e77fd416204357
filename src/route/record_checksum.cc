#include "src/route/record_checksum.h"

#include <xxhash.h>

#include <bit>
#include <vector>

namespace retrace::internal {
namespace {

std::uint64_t Seed(RoutePart part, std::int64_t keyframe) {
  return (static_cast<std::uint64_t>(part) << 40) ^ static_cast<std::uint64_t>(keyframe);
}

// Little-endian whatever the machine, so a route checks on any host.
void AppendU64(std::uint64_t value, std::vector<std::uint8_t>* out) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<std::uint8_t>(value >> (8 * i)));
}

void AppendText(const std::string& text, std::vector<std::uint8_t>* out) {
  // The length first: "ab"+"c" and "a"+"bc" differ.
  AppendU64(text.size(), out);
  out->insert(out->end(), text.begin(), text.end());
}

RouteChecksum Finish(XXH64_hash_t hash) { return static_cast<RouteChecksum>(hash); }

}  // namespace

RouteChecksum ChecksumBytes(RoutePart part, std::int64_t keyframe, std::span<const std::uint8_t> bytes) {
  return Finish(XXH3_64bits_withSeed(bytes.data(), bytes.size(), Seed(part, keyframe)));
}

RouteChecksum ChecksumKeyframeFields(std::int64_t keyframe, double timestamp, double heading_deg, double altitude_m,
                                     double mean_intensity, std::optional<double> ground_intensity) {
  std::vector<std::uint8_t> bytes;
  for (double v : {timestamp, heading_deg, altitude_m, mean_intensity})
    AppendU64(std::bit_cast<std::uint64_t>(v), &bytes);
  if (ground_intensity) AppendU64(std::bit_cast<std::uint64_t>(*ground_intensity), &bytes);
  return ChecksumBytes(RoutePart::kKeyframeFields, keyframe, bytes);
}

RouteChecksum ChecksumHeader(const std::map<std::string, std::string>& meta, const std::string& skip_key) {
  std::vector<std::uint8_t> bytes;
  for (const auto& [key, value] : meta) {
    if (key == skip_key) continue;
    AppendText(key, &bytes);
    AppendText(value, &bytes);
  }
  return ChecksumBytes(RoutePart::kHeader, 0, bytes);
}

RouteChecksum ChecksumIndex(std::int64_t keyframes, const std::string& options,
                            std::span<const std::uint8_t> vocabulary, std::span<const std::uint8_t> words) {
  // Read once per start-up: one copy of the row is cheaper to reason about
  // than a streaming state that may fail to allocate.
  std::vector<std::uint8_t> bytes;
  AppendText(options, &bytes);
  AppendU64(vocabulary.size(), &bytes);
  bytes.insert(bytes.end(), vocabulary.begin(), vocabulary.end());
  bytes.insert(bytes.end(), words.begin(), words.end());
  return ChecksumBytes(RoutePart::kKeyframeIndex, keyframes, bytes);
}

}  // namespace retrace::internal

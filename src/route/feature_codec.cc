#include "src/route/feature_codec.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace retrace::internal {
namespace {

constexpr std::uint8_t kMagic[4] = {'R', 'T', 'F', '1'};
constexpr std::size_t kHeaderBytes = 16;
constexpr std::size_t kKeypointBytes = 8;
constexpr double kPositionScale = 16.0;
constexpr std::uint16_t kNoAngle = 0xFFFF;

void Put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void Put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t Get16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t Get32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

bool Quantize(float value, std::uint16_t* out) {
  const double scaled = std::round(static_cast<double>(value) * kPositionScale);
  if (!(scaled >= 0 && scaled <= 65535)) return false;
  *out = static_cast<std::uint16_t>(scaled);
  return true;
}

}  // namespace

Status EncodeFeatures(const FeatureSet& features, std::vector<std::uint8_t>* bytes) {
  bytes->clear();
  const std::size_t n = features.keypoints.size();
  if (features.descriptors.size() != n) {
    return Status::InvalidArgument("keyframe: " + std::to_string(n) + " keypoints but " +
                                   std::to_string(features.descriptors.size()) + " descriptors");
  }
  if (features.image_width <= 0 || features.image_height <= 0 || features.image_width > 65535 ||
      features.image_height > 65535) {
    return Status::InvalidArgument("keyframe: image size " + std::to_string(features.image_width) + "x" +
                                   std::to_string(features.image_height) + " cannot be stored");
  }
  bool has_angles = false;
  for (const Keypoint& k : features.keypoints) has_angles |= k.angle >= 0;
  const std::size_t total = kHeaderBytes + n * (kKeypointBytes + (has_angles ? 2 : 0) + kBriefBytes);
  bytes->assign(total, 0);
  std::uint8_t* p = bytes->data();
  std::memcpy(p, kMagic, 4);
  Put32(p + 4, static_cast<std::uint32_t>(n));
  Put16(p + 8, static_cast<std::uint16_t>(features.image_width));
  Put16(p + 10, static_cast<std::uint16_t>(features.image_height));
  p[12] = has_angles ? 1 : 0;
  std::uint8_t* kp = p + kHeaderBytes;
  std::uint8_t* angles = kp + n * kKeypointBytes;
  std::uint8_t* descriptors = angles + (has_angles ? 2 * n : 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Keypoint& k = features.keypoints[i];
    std::uint16_t x, y, size;
    if (!Quantize(k.x, &x) || !Quantize(k.y, &y) || !Quantize(k.size, &size) || !std::isfinite(k.response) ||
        k.octave < 0 || k.octave > 7 || k.laplacian < -1 || k.laplacian > 1 || !(k.angle < 360)) {
      bytes->clear();
      return Status::InvalidArgument("keyframe: keypoint " + std::to_string(i) +
                                     " is outside what a route stores (position and size in "
                                     "[0, 4096) px, octave 0-7, finite values)");
    }
    Put16(kp + 8 * i, x);
    Put16(kp + 8 * i + 2, y);
    Put16(kp + 8 * i + 4, size);
    const double log_response = 8.0 * std::log2(std::max(1.0, static_cast<double>(k.response)));
    kp[8 * i + 6] = static_cast<std::uint8_t>(std::clamp(std::lround(log_response), 0L, 255L));
    const int sign_code = k.laplacian > 0 ? 1 : k.laplacian < 0 ? 2 : 0;
    kp[8 * i + 7] = static_cast<std::uint8_t>(k.octave | (sign_code << 3));
    if (has_angles) {
      const std::uint16_t angle =
          k.angle < 0 ? kNoAngle : static_cast<std::uint16_t>(std::min(35999L, std::lround(k.angle * 100.0)));
      Put16(angles + 2 * i, angle);
    }
    std::memcpy(descriptors + kBriefBytes * i, features.descriptors[i].data(), kBriefBytes);
  }
  return Status::Ok();
}

Status DecodeFeatures(std::span<const std::uint8_t> bytes, FeatureSet* features) {
  features->clear();
  auto corrupt = [](const std::string& what) { return Status::CorruptData("keyframe features are corrupt: " + what); };
  if (bytes.size() < kHeaderBytes) return corrupt("shorter than the 16-byte header");
  const std::uint8_t* p = bytes.data();
  if (std::memcmp(p, kMagic, 4) != 0) return corrupt("unknown format tag");
  const std::uint64_t n = Get32(p + 4);
  const int width = Get16(p + 8);
  const int height = Get16(p + 10);
  const std::uint8_t flags = p[12];
  if (width == 0 || height == 0) return corrupt("image size is zero");
  if (flags > 1 || p[13] != 0 || p[14] != 0 || p[15] != 0) return corrupt("unknown flags");
  const bool has_angles = flags & 1;
  const std::uint64_t expected = kHeaderBytes + n * (kKeypointBytes + (has_angles ? 2 : 0) + kBriefBytes);
  if (expected != bytes.size()) {
    return corrupt(std::to_string(bytes.size()) + " bytes where " + std::to_string(n) + " features need " +
                   std::to_string(expected));
  }
  const std::uint8_t* kp = p + kHeaderBytes;
  const std::uint8_t* angles = kp + n * kKeypointBytes;
  const std::uint8_t* descriptors = angles + (has_angles ? 2 * n : 0);
  features->image_width = width;
  features->image_height = height;
  features->keypoints.resize(n);
  features->descriptors.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Keypoint& k = features->keypoints[i];
    k.x = static_cast<float>(Get16(kp + 8 * i) / kPositionScale);
    k.y = static_cast<float>(Get16(kp + 8 * i + 2) / kPositionScale);
    k.size = static_cast<float>(Get16(kp + 8 * i + 4) / kPositionScale);
    k.response = static_cast<float>(std::exp2(kp[8 * i + 6] / 8.0));
    const std::uint8_t packed = kp[8 * i + 7];
    const int sign_code = (packed >> 3) & 3;
    if ((packed >> 5) != 0 || sign_code == 3) {
      features->clear();
      return corrupt("keypoint " + std::to_string(i) + " has an invalid octave/sign byte");
    }
    k.octave = packed & 7;
    k.laplacian = sign_code == 1 ? 1 : sign_code == 2 ? -1 : 0;
    k.angle = -1;
    if (has_angles) {
      const std::uint16_t angle = Get16(angles + 2 * i);
      if (angle != kNoAngle) {
        if (angle >= 36000) {
          features->clear();
          return corrupt("keypoint " + std::to_string(i) + " has an angle past 360 degrees");
        }
        k.angle = static_cast<float>(angle / 100.0);
      }
    }
    std::memcpy(features->descriptors[i].data(), descriptors + kBriefBytes * i, kBriefBytes);
  }
  return Status::Ok();
}

}  // namespace retrace::internal

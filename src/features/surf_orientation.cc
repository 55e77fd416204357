#include "src/features/surf_orientation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace retrace::internal {
namespace {

constexpr int kRadius = 6;          // samples, in units of the scale s
constexpr float kSigma = 2.5f;      // Gaussian weight, in units of s
constexpr int kWindowDegrees = 60;  // sliding window width
constexpr int kSearchStep = 5;      // window increments, degrees
constexpr int kMaxSamples = (2 * kRadius + 1) * (2 * kRadius + 1);

struct Sample {
  int dx, dy;
  float weight;
};

struct SamplePattern {
  std::array<Sample, kMaxSamples> samples{};
  int count = 0;
};

SamplePattern MakePattern() {
  SamplePattern pattern;
  for (int dy = -kRadius; dy <= kRadius; ++dy) {
    for (int dx = -kRadius; dx <= kRadius; ++dx) {
      if (dx * dx + dy * dy > kRadius * kRadius) continue;
      const auto r2 = static_cast<float>(dx * dx + dy * dy);
      pattern.samples[pattern.count++] = {dx, dy, std::exp(-r2 / (2 * kSigma * kSigma))};
    }
  }
  return pattern;
}

float DegreesOf(float y, float x) {
  float degrees = std::atan2(y, x) * (180.0f / std::numbers::pi_v<float>);
  if (degrees < 0) degrees += 360.0f;
  if (degrees >= 360.0f) degrees -= 360.0f;
  return degrees;
}

}  // namespace

void AssignSurfOrientations(const IntegralImage& integral, std::vector<Keypoint>* keypoints) {
  static const SamplePattern pattern = MakePattern();
  std::array<float, kMaxSamples> response_x{}, response_y{}, angle{};
  for (Keypoint& kp : *keypoints) {
    const float scale = 1.2f * kp.size / 9.0f;
    // Haar wavelet of side 4s, kept even so both halves are equal.
    const int side = 2 * std::max(1, static_cast<int>(std::lround(2.0f * scale)));
    const int half = side / 2;
    int n = 0;
    for (int k = 0; k < pattern.count; ++k) {
      const Sample& s = pattern.samples[k];
      const int x = static_cast<int>(std::lround(kp.x + static_cast<float>(s.dx) * scale)) - half;
      const int y = static_cast<int>(std::lround(kp.y + static_cast<float>(s.dy) * scale)) - half;
      if (x < 0 || y < 0 || x + side > integral.width() || y + side > integral.height()) continue;
      const auto sum = [&](int x0, int y0, int x1, int y1) {
        return static_cast<float>(integral.BoxSum(x0, y0, x1, y1));
      };
      const float rx = sum(x + half, y, x + side, y + side) - sum(x, y, x + half, y + side);
      const float ry = sum(x, y + half, x + side, y + side) - sum(x, y, x + side, y + half);
      response_x[n] = rx * s.weight;
      response_y[n] = ry * s.weight;
      angle[n] = DegreesOf(response_y[n], response_x[n]);
      ++n;
    }
    float best_norm = -1, best_x = 0, best_y = 0;
    for (int start = 0; start < 360; start += kSearchStep) {
      float sx = 0, sy = 0;
      for (int k = 0; k < n; ++k) {
        float d = std::fabs(angle[k] - static_cast<float>(start));
        if (d > 180.0f) d = 360.0f - d;
        if (d < kWindowDegrees / 2.0f) {
          sx += response_x[k];
          sy += response_y[k];
        }
      }
      const float norm = sx * sx + sy * sy;
      if (norm > best_norm) {
        best_norm = norm;
        best_x = sx;
        best_y = sy;
      }
    }
    kp.angle = (best_norm > 0) ? DegreesOf(best_y, best_x) : 0.0f;
  }
}

}  // namespace retrace::internal

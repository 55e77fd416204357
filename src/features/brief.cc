#include "retrace/features/brief.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "retrace/features/integral_image.h"
#include "src/features/brief_pattern.h"

namespace retrace {

Status BriefOptions::Check() const {
  auto invalid = [](const std::string& what) { return Status::InvalidArgument("BriefOptions: " + what); };
  if (bytes != kBriefBytes) {
    return invalid("bytes must be 32 (the only BRIEF length retrace stores), got " + std::to_string(bytes));
  }
  if (patch_size != 48) {
    return invalid("patch_size must be 48, the size the fixed test pattern was drawn for, got " +
                   std::to_string(patch_size));
  }
  if (kernel_size < 3 || kernel_size > 15 || kernel_size % 2 == 0) {
    return invalid("kernel_size must be odd and in [3, 15], got " + std::to_string(kernel_size));
  }
  if (pattern) {
    for (int k = 0; k < kBriefTests; ++k) {
      const BriefTest& t = (*pattern)[static_cast<std::size_t>(k)];
      for (int v : {t.x1, t.y1, t.x2, t.y2}) {
        if (std::abs(v) > kBriefPatternRadius) {
          return invalid("test " + std::to_string(k) + " of the pattern reaches " + std::to_string(v) +
                         " px; tests must stay within +-" + std::to_string(kBriefPatternRadius));
        }
      }
    }
  }
  return Status::Ok();
}

const BriefPattern& DefaultBriefPattern() { return internal::kBriefPattern; }

BriefPattern RandomBriefPattern(std::uint64_t seed) {
  std::mt19937_64 random(seed);
  auto uniform = [&random] {  // in (0, 1]: 53 random bits
    return (static_cast<double>(random() >> 11) + 1.0) * 0x1.0p-53;
  };
  auto coordinate = [&] {
    const double sigma = 48.0 / 5.0;
    const double gauss = std::sqrt(-2.0 * std::log(uniform())) * std::cos(2.0 * std::numbers::pi * uniform());
    return static_cast<std::int8_t>(
        std::clamp(std::lround(sigma * gauss), -long{kBriefPatternRadius}, long{kBriefPatternRadius}));
  };
  BriefPattern pattern;
  for (BriefTest& test : pattern) {
    do {
      test = {coordinate(), coordinate(), coordinate(), coordinate()};
    } while (test.x1 == test.x2 && test.y1 == test.y2);
  }
  return pattern;
}

namespace {

// Radius of the pattern once rotated to any angle.
int SteeredRadius(const BriefPattern& pattern) {
  double radius = 0;
  for (const BriefTest& t : pattern) {
    radius = std::max({radius, std::hypot(t.x1, t.y1), std::hypot(t.x2, t.y2)});
  }
  return static_cast<int>(std::ceil(radius));
}

}  // namespace

struct BriefExtractor::Impl {
  BriefOptions options;
  const BriefPattern* pattern = &internal::kBriefPattern;
  Status options_status;
  int margin = 0;
  IntegralImage integral;  // for Compute(image)
  // Box-smoothed image: smoothed[y * width + x] is the sum of the
  // kernel_size^2 box centred on (x, y); sums compare like means since every
  // box has the same area. 0 where the box does not fit.
  std::vector<std::uint16_t> smoothed;
  // Pattern offsets as index differences for the current image width.
  std::vector<int> offsets;  // 2 per test
  int offsets_width = -1;

  void Smooth(const IntegralImage& table);
};

void BriefExtractor::Impl::Smooth(const IntegralImage& table) {
  const int width = table.width();
  const int height = table.height();
  const int half = options.kernel_size / 2;
  const int side = options.kernel_size;
  smoothed.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  for (int y = half; y + half < height; ++y) {
    const auto* top = reinterpret_cast<const std::uint32_t*>(table.row(y - half));
    const auto* bottom = reinterpret_cast<const std::uint32_t*>(table.row(y - half + side));
    std::uint16_t* out = smoothed.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
    // Plain loop on purpose: GCC vectorises it, and a 15x15 box of 255s
    // (57375) still fits 16 bits.
    for (int x = 0; x + side <= width; ++x) {
      out[x + half] = static_cast<std::uint16_t>(bottom[x + side] - bottom[x] - top[x + side] + top[x]);
    }
  }
  if (offsets_width != width) {
    offsets.resize(2 * internal::kBriefTests);
    for (int k = 0; k < internal::kBriefTests; ++k) {
      const BriefTest& t = (*pattern)[static_cast<std::size_t>(k)];
      offsets[2 * static_cast<std::size_t>(k)] = t.y1 * width + t.x1;
      offsets[2 * static_cast<std::size_t>(k) + 1] = t.y2 * width + t.x2;
    }
    offsets_width = width;
  }
}

BriefExtractor::BriefExtractor(BriefOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  impl_->options_status = options.Check();
  if (options.pattern && impl_->options_status.ok()) impl_->pattern = options.pattern.get();
  const int radius = options.steered ? SteeredRadius(*impl_->pattern) : kBriefPatternRadius;
  impl_->margin = radius + options.kernel_size / 2;
}
BriefExtractor::~BriefExtractor() = default;
BriefExtractor::BriefExtractor(BriefExtractor&&) noexcept = default;
BriefExtractor& BriefExtractor::operator=(BriefExtractor&&) noexcept = default;

const BriefOptions& BriefExtractor::options() const { return impl_->options; }
int BriefExtractor::BorderMargin() const { return impl_->margin; }

DescribeStats BriefExtractor::Compute(const cv::Mat& image, std::vector<Keypoint>* keypoints,
                                      std::vector<Descriptor>* descriptors, std::vector<int>* dropped) {
  if (Status status = impl_->integral.Compute(image); !status.ok()) {
    descriptors->clear();
    DescribeStats stats;
    stats.status = status.WithContext("BRIEF");
    return stats;
  }
  return Compute(impl_->integral, keypoints, descriptors, dropped);
}

DescribeStats BriefExtractor::Compute(const IntegralImage& integral, std::vector<Keypoint>* keypoints,
                                      std::vector<Descriptor>* descriptors, std::vector<int>* dropped) {
  const auto start = std::chrono::steady_clock::now();
  DescribeStats stats;
  descriptors->clear();
  if (!impl_->options_status.ok()) {
    stats.status = impl_->options_status;
    return stats;
  }
  if (integral.empty()) {
    stats.status = Status::InvalidArgument("BRIEF: the integral image is empty");
    return stats;
  }
  Impl& impl = *impl_;
  const int width = integral.width();
  const int height = integral.height();
  const int margin = impl.margin;
  // Smoothing the whole frame costs about as much as 200 descriptors, so a
  // frame without keypoints skips it.
  if (!keypoints->empty()) impl.Smooth(integral);

  descriptors->resize(keypoints->size());
  std::size_t kept = 0;
  for (std::size_t i = 0; i < keypoints->size(); ++i) {
    const Keypoint kp = (*keypoints)[i];
    const bool finite = std::isfinite(kp.x) && std::isfinite(kp.y);
    const int x = finite ? static_cast<int>(std::lround(kp.x)) : -1;
    const int y = finite ? static_cast<int>(std::lround(kp.y)) : -1;
    if (!finite || x < margin || y < margin || x > width - 1 - margin || y > height - 1 - margin) {
      ++stats.dropped_border;
      if (dropped != nullptr) dropped->push_back(static_cast<int>(i));
      continue;
    }
    const std::uint16_t* centre = impl.smoothed.data() + static_cast<std::size_t>(y) * width + x;
    Descriptor& d = (*descriptors)[kept];
    if (!impl.options.steered) {
      const int* offset = impl.offsets.data();
      for (int byte = 0; byte < kBriefBytes; ++byte) {
        unsigned value = 0;
        for (int bit = 0; bit < 8; ++bit, offset += 2) {
          value = (value << 1) | static_cast<unsigned>(centre[offset[0]] < centre[offset[1]]);
        }
        d[static_cast<std::size_t>(byte)] = static_cast<std::uint8_t>(value);
      }
    } else {
      const float angle = kp.angle < 0 ? 0.0f : kp.angle * (std::numbers::pi_v<float> / 180.0f);
      const float c = std::cos(angle), s = std::sin(angle);
      auto rotated = [&](int px, int py) {
        const auto rx = static_cast<int>(std::lround(c * static_cast<float>(px) - s * static_cast<float>(py)));
        const auto ry = static_cast<int>(std::lround(s * static_cast<float>(px) + c * static_cast<float>(py)));
        return centre[ry * width + rx];
      };
      const BriefTest* test = impl.pattern->data();
      for (int byte = 0; byte < kBriefBytes; ++byte) {
        unsigned value = 0;
        for (int bit = 0; bit < 8; ++bit, ++test) {
          value = (value << 1) | static_cast<unsigned>(rotated(test->x1, test->y1) < rotated(test->x2, test->y2));
        }
        d[static_cast<std::size_t>(byte)] = static_cast<std::uint8_t>(value);
      }
    }
    (*keypoints)[kept++] = kp;
  }
  keypoints->resize(kept);
  descriptors->resize(kept);
  stats.described = static_cast<int>(kept);
  stats.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

}  // namespace retrace

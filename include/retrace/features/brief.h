#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/features/keypoint.h"

namespace retrace {

class IntegralImage;

// One BRIEF intensity test: bit = smoothed(p1) < smoothed(p2), with p1, p2
// offsets from the keypoint in pixels.
struct BriefTest {
  std::int8_t x1, y1, x2, y2;
  friend bool operator==(const BriefTest&, const BriefTest&) = default;
};
inline constexpr int kBriefTests = 256;
// Largest |offset| a test may use: the 48-px patch of the seed paper, less
// one so that the 9x9 smoothing box stays inside it.
inline constexpr int kBriefPatternRadius = 23;
using BriefPattern = std::array<BriefTest, kBriefTests>;

// The committed pattern: Calonder's G II, sigma = 48 / 5, clipped to the
// radius, seed 20160527 (tools/generate_brief_pattern.py).
const BriefPattern& DefaultBriefPattern();

// Another draw from the default pattern's distribution (G II, sigma =
// 48 / 5, clipped to the radius, no test comparing a point with itself),
// the same for a seed on every platform (mt19937_64 and Box-Muller, not
// the standard library's unspecified normal_distribution). For measuring
// how much a result owes to the one committed draw, and for redrawing
// tests in pattern training. Descriptors of different patterns do not
// compare.
BriefPattern RandomBriefPattern(std::uint64_t seed);

// Options of the BRIEF descriptor (Calonder et al., ECCV 2010 / TPAMI 2012).
// Defaults are the seed paper's Table 2: 32 bytes, patch 48, kernel 9.
struct BriefOptions {
  // Descriptor length in bytes. Only 32 (256 tests) exists: the test pattern
  // and the Descriptor type are fixed so that route files stay comparable.
  int bytes = kBriefBytes;
  // Side of the square patch the tests are drawn from, in pixels. The
  // committed pattern is drawn for 48 (Gaussian sigma = 48 / 5).
  int patch_size = 48;
  // Side of the box that smooths the image before each comparison (odd,
  // 3 ... 15). Larger is more robust to noise and blur, less distinctive.
  int kernel_size = 9;
  // Rotate the pattern by each keypoint's angle ("steered BRIEF") so that
  // descriptors survive camera roll. Needs keypoints detected with
  // upright = false; the border margin grows to fit the rotated pattern.
  bool steered = false;
  // The tests; null = DefaultBriefPattern(). A pattern trained for a kind
  // of appearance change (GRIEF, Krajnik et al. 2017) goes here. Routes
  // record which pattern they were taught with: descriptors made with
  // different patterns do not compare.
  std::shared_ptr<const BriefPattern> pattern;

  // OK, or InvalidArgument naming the field that is out of range and why.
  Status Check() const;
};

// What one Compute call did.
struct DescribeStats {
  Status status;
  int described = 0;       // keypoints kept, one descriptor each
  int dropped_border = 0;  // too close to the border for the patch (or not finite)
  double milliseconds = 0;
};

// BRIEF-32 extractor with a reusable workspace (the smoothed image); after
// the first frame of a given size it allocates nothing. Not thread-safe.
class BriefExtractor {
 public:
  explicit BriefExtractor(BriefOptions options = {});
  ~BriefExtractor();
  BriefExtractor(BriefExtractor&&) noexcept;
  BriefExtractor& operator=(BriefExtractor&&) noexcept;

  const BriefOptions& options() const;

  // Smallest distance, in pixels, from a keypoint's rounded position to the
  // first or last row or column for it to be described: the pattern radius
  // plus half the kernel, 27 upright, 37 steered.
  int BorderMargin() const;

  // Describes *keypoints in an 8-bit image. Keypoints too close to the
  // border are removed from *keypoints (the order of the rest is kept) and,
  // when `dropped` is given, their indices in the input are appended to it.
  // On return descriptors->size() == keypoints->size().
  DescribeStats Compute(const cv::Mat& image, std::vector<Keypoint>* keypoints, std::vector<Descriptor>* descriptors,
                        std::vector<int>* dropped = nullptr);

  // The same on an integral image the caller already has.
  DescribeStats Compute(const IntegralImage& integral, std::vector<Keypoint>* keypoints,
                        std::vector<Descriptor>* descriptors, std::vector<int>* dropped = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace

#include "retrace/features/star_detector.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "retrace/core/image.h"
#include "retrace/features/integral_image.h"
#include "src/features/diamond_integral.h"

namespace retrace {
namespace {

// Outer half-sizes of OpenCV's StarDetector filters; each inner star has
// half the outer's half-size.
constexpr std::array<int, 12> kOuterHalfSizes = {2, 4, 6, 8, 12, 16, 22, 32, 46, 64, 90, 128};

// Filter index of pixels in the border, where no response is computed: it
// must differ from every real index for the line test's "same filter" map.
constexpr std::uint8_t kNotComputed = 255;

int FilterCount(int max_size) {
  int count = 0;
  while (count < static_cast<int>(kOuterHalfSizes.size()) && kOuterHalfSizes[count] < max_size) ++count;
  return count;
}

// The 45-degree square of a star with upright half-size n (OpenCV's
// proportion, so the star is close to an octagon).
int DiamondRadius(int n) { return n + n / 2; }

double StarArea(int n) {
  const double side = 2.0 * n + 1;
  const double m = DiamondRadius(n);
  return side * side + 2 * m * m + 2 * m + 1;
}

}  // namespace

Status StarOptions::Check() const {
  auto bad = [](const std::string& what) { return Status::InvalidArgument("StarOptions: " + what); };
  if (max_size <= kOuterHalfSizes[0]) {
    return bad("max_size must be > " + std::to_string(kOuterHalfSizes[0]) + " (the smallest filter), got " +
               std::to_string(max_size));
  }
  if (!std::isfinite(response_threshold) || response_threshold < 0) {
    return bad("response_threshold must be finite and >= 0, got " + std::to_string(response_threshold));
  }
  if (suppress_nonmax_size < 3 || suppress_nonmax_size % 2 == 0) {
    return bad("suppress_nonmax_size must be odd and >= 3, got " + std::to_string(suppress_nonmax_size));
  }
  if (!(line_threshold_projected > 0) || !(line_threshold_binarized > 0)) {
    return bad("line thresholds must be > 0 (a larger one rejects fewer edges)");
  }
  if (max_keypoints < 0) return bad("max_keypoints must be >= 0 (0 keeps all), got " + std::to_string(max_keypoints));
  return Status::Ok();
}

int StarOptions::Border() const {
  const int filters = std::max(1, FilterCount(max_size));
  return DiamondRadius(kOuterHalfSizes[filters - 1]) + 1;
}

struct StarDetector::Impl {
  StarOptions options;
  Status options_status;
  cv::Mat gray_buffer;
  IntegralImage integral;
  DiamondIntegral diamonds;
  // Best response over the filters at each pixel and the index of the
  // filter that gave it (0 and kNotComputed in the border).
  cv::Mat response;              // CV_32F
  cv::Mat filter;                // CV_8U
  std::vector<float> star_rows;  // one row of sums per distinct star
  // Inner stars 2, 4, 8 and 16 are also outer stars of smaller filters, so
  // each distinct star is summed once per row (11 instead of 16 of them):
  // their half-sizes, and for each filter the rows of its outer and inner
  // star. Fixed by the options, so worked out once.
  std::vector<int> star_half_sizes;
  std::vector<std::pair<std::size_t, std::size_t>> filter_stars;  // (outer, inner) row

  explicit Impl(const StarOptions& o) : options(o), options_status(o.Check()) {
    auto row_of = [this](int n) {
      auto at = std::find(star_half_sizes.begin(), star_half_sizes.end(), n);
      if (at == star_half_sizes.end()) at = star_half_sizes.insert(at, n);
      return static_cast<std::size_t>(at - star_half_sizes.begin());
    };
    for (int f = 0; f < FilterCount(o.max_size); ++f) {
      const std::size_t outer = row_of(kOuterHalfSizes[f]);
      filter_stars.emplace_back(outer, row_of(kOuterHalfSizes[f] / 2));
    }
  }

  // Sum of the star of half-size n centred on x0 .. x0 + count - 1 in row y.
  void StarSums(int y, int x0, int count, int n, float* out) const {
    const int m = DiamondRadius(n);
    const auto* box_top = reinterpret_cast<const std::uint32_t*>(integral.row(y - n));
    const auto* box_bottom = reinterpret_cast<const std::uint32_t*>(integral.row(y + n + 1));
    // DiamondSum's eight terms, each a row of one table read at x + shift.
    const std::uint32_t* anti_low = diamonds.AntiRow(y + m) + 1;
    const std::uint32_t* anti_mid_right = diamonds.AntiRow(y - 1) + m + 2;
    const std::uint32_t* diag_low = diamonds.DiagRow(y + m);
    const std::uint32_t* diag_mid_left = diamonds.DiagRow(y - 1) - m - 1;
    const std::uint32_t* diag_mid_right = diamonds.DiagRow(y - 1) + m;
    const std::uint32_t* diag_top = diamonds.DiagRow(y - m - 1);
    const std::uint32_t* anti_mid_left = diamonds.AntiRow(y - 1) - m + 1;
    const std::uint32_t* anti_top = diamonds.AntiRow(y - m - 1) + 1;
    for (int i = 0; i < count; ++i) {
      const int x = x0 + i;
      const std::uint32_t box = box_bottom[x + n + 1] - box_bottom[x - n] - box_top[x + n + 1] + box_top[x - n];
      const std::uint32_t diamond = anti_low[x] - anti_mid_right[x] - diag_low[x] + diag_mid_left[x] +
                                    diag_mid_right[x] - diag_top[x] - anti_mid_left[x] + anti_top[x];
      // A star sums to far less than 2^31: through int32, because SSE2 has
      // no unsigned conversion to float and the loop would not vectorise.
      out[i] = static_cast<float>(static_cast<std::int32_t>(box + diamond));
    }
  }

  void ComputeResponses(int border) {
    const int width = integral.width();
    const int height = integral.height();
    response.create(height, width, CV_32F);
    filter.create(height, width, CV_8U);
    response.setTo(0);
    filter.setTo(kNotComputed);
    const auto count = static_cast<std::size_t>(width - 2 * border);
    star_rows.resize(star_half_sizes.size() * count);
    auto star_row = [&](std::size_t row) { return star_rows.data() + row * count; };
    for (int y = border; y < height - border; ++y) {
      for (std::size_t k = 0; k < star_half_sizes.size(); ++k) {
        StarSums(y, border, static_cast<int>(count), star_half_sizes[k], star_row(k));
      }
      float* best = response.ptr<float>(y) + border;
      std::uint8_t* best_filter = filter.ptr<std::uint8_t>(y) + border;
      for (std::size_t f = 0; f < filter_stars.size(); ++f) {
        const int outer = kOuterHalfSizes[f];
        const float* outer_sum = star_row(filter_stars[f].first);
        const float* inner_sum = star_row(filter_stars[f].second);
        const double inner_area = StarArea(outer / 2);
        const auto ring_weight = static_cast<float>(1 / (StarArea(outer) - inner_area));
        const auto inner_weight = static_cast<float>(1 / inner_area);
        for (std::size_t i = 0; i < count; ++i) {
          // Ring mean - inner mean: positive where the centre is darker.
          const float value = (outer_sum[i] - inner_sum[i]) * ring_weight - inner_sum[i] * inner_weight;
          if (f == 0 || value * value > best[i] * best[i]) {
            best[i] = value;
            best_filter[i] = static_cast<std::uint8_t>(f);
          }
        }
      }
    }
  }

  bool IsStrictExtremum(int x, int y, float value) const {
    const int half = options.suppress_nonmax_size / 2;
    for (int dy = -half; dy <= half; ++dy) {
      const float* row = response.ptr<float>(y + dy);
      for (int dx = -half; dx <= half; ++dx) {
        if (dx == 0 && dy == 0) continue;
        if (value > 0 ? row[x + dx] >= value : row[x + dx] <= value) return false;
      }
    }
    return true;
  }

  // Elongation tests of OpenCV's StarDetector: the point's neighbourhood,
  // sampled every n/4 px out to n (n = the winning outer half-size), must
  // not look like an edge, neither in the response's gradient nor in where
  // the same filter wins.
  bool LooksLikeLine(int x, int y) const {
    const int f = filter.at<std::uint8_t>(y, x);
    const int n = kOuterHalfSizes[f];
    const int step = std::max(1, n / 4);
    const int radius = 4 * step;
    if (x - radius - 1 < 0 || y - radius - 1 < 0 || x + radius + 1 >= response.cols ||
        y + radius + 1 >= response.rows) {
      return true;  // the window leaves the image: too little to judge, treated as unsafe
    }
    double gxx = 0, gyy = 0, gxy = 0;
    int bxx = 0, byy = 0, bxy = 0;
    for (int yy = y - radius; yy <= y + radius; yy += step) {
      const float* r = response.ptr<float>(yy);
      const float* up = response.ptr<float>(yy - 1);
      const float* down = response.ptr<float>(yy + 1);
      const std::uint8_t* s = filter.ptr<std::uint8_t>(yy);
      const std::uint8_t* s_up = filter.ptr<std::uint8_t>(yy - 1);
      const std::uint8_t* s_down = filter.ptr<std::uint8_t>(yy + 1);
      for (int xx = x - radius; xx <= x + radius; xx += step) {
        const double gx = r[xx + 1] - r[xx - 1];
        const double gy = down[xx] - up[xx];
        gxx += gx * gx;
        gyy += gy * gy;
        gxy += gx * gy;
        const int bx = (s[xx + 1] == f) - (s[xx - 1] == f);
        const int by = (s_down[xx] == f) - (s_up[xx] == f);
        bxx += bx * bx;
        byy += by * by;
        bxy += bx * by;
      }
    }
    const double trace = gxx + gyy;
    if (trace * trace >= options.line_threshold_projected * (gxx * gyy - gxy * gxy)) return true;
    const double btrace = bxx + byy;
    return btrace * btrace >=
           options.line_threshold_binarized * (static_cast<double>(bxx) * byy - static_cast<double>(bxy) * bxy);
  }
};

StarDetector::StarDetector(StarOptions options) : impl_(std::make_unique<Impl>(options)) {}
StarDetector::~StarDetector() = default;
StarDetector::StarDetector(StarDetector&&) noexcept = default;
StarDetector& StarDetector::operator=(StarDetector&&) noexcept = default;

const StarOptions& StarDetector::options() const { return impl_->options; }

StarDetectionStats StarDetector::Detect(const cv::Mat& image, std::vector<Keypoint>* keypoints) {
  const auto start = std::chrono::steady_clock::now();
  StarDetectionStats stats;
  keypoints->clear();
  Impl& impl = *impl_;
  if (!impl.options_status.ok()) {
    stats.status = impl.options_status;
    return stats;
  }
  if (Status status = CheckImage8U(image, 1, 1); !status.ok()) {
    stats.status = status.WithContext("STAR detector");
    return stats;
  }
  const cv::Mat& gray = AsGray8(image, &impl.gray_buffer);
  const StarOptions& o = impl.options;
  const int border = o.Border();
  const int margin = border + o.suppress_nonmax_size / 2;
  if (gray.cols <= 2 * margin || gray.rows <= 2 * margin) {
    stats.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return stats;  // nothing fits: no keypoints, not an error
  }
  if (Status status = impl.integral.Compute(gray); !status.ok()) {
    stats.status = status.WithContext("STAR detector");
    return stats;
  }
  impl.diamonds.Compute(gray);
  impl.ComputeResponses(border);

  const auto threshold = static_cast<float>(o.response_threshold);
  for (int y = margin; y < gray.rows - margin; ++y) {
    const float* row = impl.response.ptr<float>(y);
    for (int x = margin; x < gray.cols - margin; ++x) {
      const float value = row[x];
      if (!(std::abs(value) > threshold) || !impl.IsStrictExtremum(x, y, value)) continue;
      ++stats.extrema;
      if (impl.LooksLikeLine(x, y)) {
        ++stats.rejected_lines;
        continue;
      }
      Keypoint k;
      k.x = static_cast<float>(x);
      k.y = static_cast<float>(y);
      k.size = static_cast<float>(2 * kOuterHalfSizes[impl.filter.at<std::uint8_t>(y, x)] + 1);
      k.response = std::abs(value);
      k.laplacian = value > 0 ? 1 : -1;
      keypoints->push_back(k);
    }
  }
  // Ties by y, then x, spelled out: std::stable_sort would allocate a
  // buffer on every frame. With a cap, nth_element picks the kept points
  // and only they are sorted, as in Fast-Hessian.
  auto stronger = [](const Keypoint& a, const Keypoint& b) {
    if (a.response != b.response) return a.response > b.response;
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  };
  if (o.max_keypoints > 0 && static_cast<int>(keypoints->size()) > o.max_keypoints) {
    stats.dropped_by_cap = static_cast<int>(keypoints->size()) - o.max_keypoints;
    const auto kept_end = keypoints->begin() + o.max_keypoints;
    std::nth_element(keypoints->begin(), kept_end, keypoints->end(), stronger);
    keypoints->erase(kept_end, keypoints->end());
  }
  std::sort(keypoints->begin(), keypoints->end(), stronger);
  stats.keypoints = static_cast<int>(keypoints->size());
  stats.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

}  // namespace retrace

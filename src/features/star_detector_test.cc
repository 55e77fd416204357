#include "retrace/features/star_detector.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <set>
#include <utility>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "src/features/diamond_integral.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

// A textured scene, so extrema exist at every scale.
cv::Mat TexturedScene(int width, int height, int seed) { return testing::BlurredNoise(width, height, seed, 3.0); }

std::uint64_t BruteDiamond(const cv::Mat& image, int cx, int cy, int m) {
  std::uint64_t sum = 0;
  for (int y = cy - m; y <= cy + m; ++y) {
    for (int x = cx - m; x <= cx + m; ++x) {
      if (std::abs(x - cx) + std::abs(y - cy) <= m) sum += image.at<std::uint8_t>(y, x);
    }
  }
  return sum;
}

TEST(DiamondIntegral, EveryDiamondInsideMatchesBruteForce) {
  cv::RNG rng(7);
  cv::Mat image(29, 37, CV_8UC1);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  DiamondIntegral diamonds;
  diamonds.Compute(image);
  int checked = 0;
  for (int cy = 0; cy < image.rows; ++cy) {
    for (int cx = 0; cx < image.cols; ++cx) {
      for (int m = 0; m <= std::min({cx, cy, image.cols - 1 - cx, image.rows - 1 - cy}); ++m) {
        ASSERT_EQ(diamonds.DiamondSum(cx, cy, m), BruteDiamond(image, cx, cy, m))
            << "cx " << cx << " cy " << cy << " m " << m;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 3000);
}

// The detector's filter, written from its definition: (ring mean - inner
// mean) of the stars of half-size n and n / 2, a star being the upright
// square of half-size n plus the diamond of radius n + n / 2.
double BruteStarSum(const cv::Mat& image, int cx, int cy, int n) {
  double sum = static_cast<double>(BruteDiamond(image, cx, cy, n + n / 2));
  for (int y = cy - n; y <= cy + n; ++y) {
    for (int x = cx - n; x <= cx + n; ++x) sum += image.at<std::uint8_t>(y, x);
  }
  return sum;
}

double BruteStarArea(int n) {
  const double m = n + n / 2;
  return (2.0 * n + 1) * (2.0 * n + 1) + 2 * m * m + 2 * m + 1;
}

// Best filter (by |value|) at one pixel: (value, outer half-size).
std::pair<double, int> BruteBestResponse(const cv::Mat& image, int x, int y, int max_size) {
  const int outer_sizes[] = {2, 4, 6, 8, 12, 16, 22, 32, 46, 64, 90, 128};
  std::pair<double, int> best{0, 0};
  for (int n : outer_sizes) {
    if (n >= max_size) break;
    const double inner = BruteStarSum(image, x, y, n / 2);
    const double outer = BruteStarSum(image, x, y, n);
    const double inner_area = BruteStarArea(n / 2);
    const double value = (outer - inner) / (BruteStarArea(n) - inner_area) - inner / inner_area;
    if (best.second == 0 || value * value > best.first * best.first) best = {value, n};
  }
  return best;
}

TEST(StarOptions, DefaultsAreOpenCVsAndValid) {
  const StarOptions options;
  EXPECT_TRUE(options.Check().ok());
  EXPECT_EQ(options.max_size, 45);
  EXPECT_EQ(options.suppress_nonmax_size, 5);
  EXPECT_EQ(options.line_threshold_projected, 10);
  EXPECT_EQ(options.line_threshold_binarized, 8);
  // The largest filter kept is 32, whose diamond reaches 48 px.
  EXPECT_EQ(options.Border(), 49);
}

TEST(StarOptions, CheckNamesTheBadField) {
  StarOptions options;
  options.max_size = 2;
  EXPECT_NE(options.Check().message().find("max_size"), std::string::npos);
  options = {};
  options.suppress_nonmax_size = 4;
  EXPECT_NE(options.Check().message().find("suppress_nonmax_size"), std::string::npos);
  options = {};
  options.response_threshold = std::nan("");
  EXPECT_NE(options.Check().message().find("response_threshold"), std::string::npos);
  options = {};
  options.line_threshold_binarized = 0;
  EXPECT_NE(options.Check().message().find("line"), std::string::npos);
  options = {};
  options.max_keypoints = -1;
  EXPECT_NE(options.Check().message().find("max_keypoints"), std::string::npos);
}

TEST(StarDetector, KeypointsAreTheFiltersStrictExtremaComputedByBruteForce) {
  const cv::Mat scene = TexturedScene(160, 130, 3);
  StarOptions options;
  options.max_size = 13;  // filters 2 .. 12: a small border, a fast brute force
  StarDetector detector(options);
  std::vector<Keypoint> keypoints;
  const StarDetectionStats stats = detector.Detect(scene, &keypoints);
  ASSERT_TRUE(stats.status.ok()) << stats.status.ToString();
  ASSERT_GT(keypoints.size(), 10u);
  EXPECT_EQ(stats.keypoints + stats.rejected_lines, stats.extrema);
  for (std::size_t i = 0; i < std::min<std::size_t>(keypoints.size(), 25); ++i) {
    const Keypoint& k = keypoints[i];
    const int x = static_cast<int>(k.x), y = static_cast<int>(k.y);
    const auto [value, n] = BruteBestResponse(scene, x, y, options.max_size);
    EXPECT_NEAR(k.response, std::abs(value), 1e-3 * std::abs(value) + 1e-4) << "keypoint " << i;
    EXPECT_EQ(k.size, 2 * n + 1) << "keypoint " << i;
    EXPECT_EQ(k.laplacian, value > 0 ? 1 : -1);
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const double other = BruteBestResponse(scene, x + dx, y + dy, options.max_size).first;
        if (value > 0) {
          EXPECT_LT(other, value) << "keypoint " << i << " neighbour " << dx << "," << dy;
        } else {
          EXPECT_GT(other, value) << "keypoint " << i << " neighbour " << dx << "," << dy;
        }
      }
    }
    if (i > 0) {
      EXPECT_GE(keypoints[i - 1].response, k.response);
    }
  }
}

TEST(StarDetector, FindsBlobsAtTheirCentresWithTheirPolarity) {
  cv::Mat image(200, 240, CV_8UC1, cv::Scalar(200));
  cv::circle(image, cv::Point(80, 100), 9, cv::Scalar(30), cv::FILLED, cv::LINE_AA);
  cv::Mat bright(200, 240, CV_8UC1, cv::Scalar(40));
  cv::circle(bright, cv::Point(150, 90), 9, cv::Scalar(230), cv::FILLED, cv::LINE_AA);
  StarDetector detector;
  std::vector<Keypoint> keypoints;
  ASSERT_TRUE(detector.Detect(image, &keypoints).status.ok());
  ASSERT_FALSE(keypoints.empty());
  EXPECT_NEAR(keypoints[0].x, 80, 1);
  EXPECT_NEAR(keypoints[0].y, 100, 1);
  EXPECT_EQ(keypoints[0].laplacian, 1);  // dark blob
  // A radius-9 disc is best matched by an inner star of about its size.
  EXPECT_GE(keypoints[0].size, 2 * 12 + 1);
  EXPECT_LE(keypoints[0].size, 2 * 22 + 1);
  ASSERT_TRUE(detector.Detect(bright, &keypoints).status.ok());
  ASSERT_FALSE(keypoints.empty());
  EXPECT_NEAR(keypoints[0].x, 150, 1);
  EXPECT_NEAR(keypoints[0].y, 90, 1);
  EXPECT_EQ(keypoints[0].laplacian, -1);
}

TEST(StarDetector, RejectsStraightEdgesThatWouldOtherwiseFire) {
  // A long bar: the response has a ridge along it, with spurious maxima.
  cv::Mat image(200, 300, CV_8UC1, cv::Scalar(60));
  cv::line(image, cv::Point(40, 70), cv::Point(260, 130), cv::Scalar(220), 5, cv::LINE_AA);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  StarOptions no_line_test;
  no_line_test.line_threshold_projected = 1e12;
  no_line_test.line_threshold_binarized = 1e12;
  std::vector<Keypoint> keypoints;
  StarDetector permissive(no_line_test);
  ASSERT_TRUE(permissive.Detect(image, &keypoints).status.ok());
  // Only the middle of the bar is away from its ends, where real corners are.
  auto on_bar_middle = [](const Keypoint& k) { return k.x > 110 && k.x < 190; };
  const auto spurious = std::count_if(keypoints.begin(), keypoints.end(), on_bar_middle);
  ASSERT_GT(spurious, 0) << "the bar must produce extrema for the test to mean anything";
  StarDetector detector;
  StarDetectionStats stats = detector.Detect(image, &keypoints);
  ASSERT_TRUE(stats.status.ok());
  EXPECT_EQ(std::count_if(keypoints.begin(), keypoints.end(), on_bar_middle), 0);
  EXPECT_GT(stats.rejected_lines, 0);
}

TEST(StarDetector, KeypointsMoveWithTheImage) {
  const cv::Mat scene = TexturedScene(300, 240, 11);
  const int shift_x = 7, shift_y = 5;
  const cv::Mat shifted = scene(cv::Rect(shift_x, shift_y, 260, 200)).clone();
  const cv::Mat original = scene(cv::Rect(0, 0, 260 + shift_x, 200 + shift_y)).clone();
  StarDetector detector;
  std::vector<Keypoint> a, b;
  ASSERT_TRUE(detector.Detect(original, &a).status.ok());
  ASSERT_TRUE(detector.Detect(shifted, &b).status.ok());
  std::set<std::pair<int, int>> in_a;
  for (const Keypoint& k : a) in_a.insert({static_cast<int>(k.x) - shift_x, static_cast<int>(k.y) - shift_y});
  ASSERT_GT(b.size(), 5u);
  int found = 0, inside = 0;
  const int border = StarOptions{}.Border() + 2;
  for (const Keypoint& k : b) {
    // Points near the crop's border see a different neighbourhood.
    const int x = static_cast<int>(k.x), y = static_cast<int>(k.y);
    if (x < border + 32 || y < border + 32 || x > 260 - border - 32 || y > 200 - border - 32) continue;
    ++inside;
    found += in_a.count({x, y}) ? 1 : 0;
  }
  ASSERT_GT(inside, 0);
  EXPECT_EQ(found, inside);
}

TEST(StarDetector, CapKeepsTheStrongest) {
  const cv::Mat scene = TexturedScene(320, 240, 5);
  StarDetector all;
  std::vector<Keypoint> every, capped;
  ASSERT_TRUE(all.Detect(scene, &every).status.ok());
  ASSERT_GT(every.size(), 12u);
  StarOptions options;
  options.max_keypoints = 12;
  StarDetector detector(options);
  const StarDetectionStats stats = detector.Detect(scene, &capped);
  ASSERT_EQ(capped.size(), 12u);
  EXPECT_EQ(stats.dropped_by_cap, static_cast<int>(every.size()) - 12);
  for (std::size_t i = 0; i < capped.size(); ++i) {
    EXPECT_EQ(capped[i].x, every[i].x);
    EXPECT_EQ(capped[i].y, every[i].y);
  }
}

TEST(StarDetector, BadInputGivesStatusNotCrash) {
  StarDetector detector;
  std::vector<Keypoint> keypoints{Keypoint{}};
  StarDetectionStats stats = detector.Detect(cv::Mat(), &keypoints);
  EXPECT_FALSE(stats.status.ok());
  EXPECT_TRUE(keypoints.empty());
  stats = detector.Detect(cv::Mat(100, 100, CV_16UC1, cv::Scalar(0)), &keypoints);
  EXPECT_FALSE(stats.status.ok());
  // Too small for the border: nothing to find, but not an error.
  stats = detector.Detect(TexturedScene(90, 90, 1), &keypoints);
  EXPECT_TRUE(stats.status.ok());
  EXPECT_TRUE(keypoints.empty());
  StarOptions bad;
  bad.suppress_nonmax_size = 2;
  StarDetector misconfigured(bad);
  stats = misconfigured.Detect(TexturedScene(200, 200, 1), &keypoints);
  EXPECT_NE(stats.status.message().find("suppress_nonmax_size"), std::string::npos);
  // Colour input is converted, and gives the grey image's keypoints.
  const cv::Mat grey = TexturedScene(200, 180, 2);
  cv::Mat colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  std::vector<Keypoint> from_grey, from_colour;
  ASSERT_TRUE(detector.Detect(grey, &from_grey).status.ok());
  ASSERT_TRUE(detector.Detect(colour, &from_colour).status.ok());
  ASSERT_EQ(from_grey.size(), from_colour.size());
}

}  // namespace
}  // namespace retrace

#include "retrace/heading/heading_registration.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <utility>

#include <opencv2/features2d.hpp>

#include "retrace/matching/hamming_matcher.h"

namespace retrace {

namespace {

// Nearest and second-nearest of every row of `a` among the rows of `b`.
std::vector<BestTwoMatch> BestTwo(const cv::Mat& a, const cv::Mat& b) {
  std::vector<BestTwoMatch> out(a.rows);
  if (a.empty() || b.empty()) return out;
  if (a.type() == CV_8U && a.cols == kBriefBytes) {
    auto rows = [](const cv::Mat& m) {
      return std::span<const Descriptor>(reinterpret_cast<const Descriptor*>(m.data), m.rows);
    };
    HammingMatcher matcher(rows(b));
    matcher.MatchBestTwo(rows(a), &out);
    return out;
  }
  // SIFT (float): OpenCV's brute force; distances scaled to integers so
  // the same ratio test applies.
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(a, b, knn, 2);
  for (int i = 0; i < a.rows; ++i) {
    if (!knn[i].empty()) {
      out[i].best_train = knn[i][0].trainIdx;
      out[i].best_distance = static_cast<int>(std::lround(knn[i][0].distance * 1000));
    }
    if (knn[i].size() > 1) {
      out[i].second_train = knn[i][1].trainIdx;
      out[i].second_distance = static_cast<int>(std::lround(knn[i][1].distance * 1000));
    }
  }
  return out;
}

// BestTwo within groups of equal Laplacian sign: a dark blob never
// describes the same thing as a bright one (SURF's own matching trick).
std::vector<BestTwoMatch> BestTwoSameSign(const Detected& a, const Detected& b) {
  std::vector<BestTwoMatch> out(a.points.size());
  for (int sign : {-1, 0, 1}) {
    std::vector<int> ia, ib;
    for (int i = 0; i < static_cast<int>(a.sign.size()); ++i)
      if (a.sign[i] == sign) ia.push_back(i);
    for (int j = 0; j < static_cast<int>(b.sign.size()); ++j)
      if (b.sign[j] == sign) ib.push_back(j);
    if (ia.empty()) continue;
    cv::Mat da(static_cast<int>(ia.size()), a.descriptors.cols, a.descriptors.type());
    cv::Mat db(static_cast<int>(ib.size()), b.descriptors.cols, b.descriptors.type());
    for (std::size_t i = 0; i < ia.size(); ++i) a.descriptors.row(ia[i]).copyTo(da.row(static_cast<int>(i)));
    for (std::size_t j = 0; j < ib.size(); ++j) b.descriptors.row(ib[j]).copyTo(db.row(static_cast<int>(j)));
    const std::vector<BestTwoMatch> group = BestTwo(da, db);
    for (std::size_t i = 0; i < ia.size(); ++i) {
      BestTwoMatch m = group[i];
      if (m.best_train >= 0) m.best_train = ib[m.best_train];
      if (m.second_train >= 0) m.second_train = ib[m.second_train];
      out[ia[i]] = m;
    }
  }
  return out;
}

// The mean of the values in the `window`-wide interval that holds the most
// of them: a histogram bin free to slide. `sorted` is sorted, not empty.
double DensestWindowMean(const std::vector<double>& sorted, double window) {
  std::size_t best_count = 0, first = 0;
  double window_sum = 0, best_sum = 0;
  for (std::size_t last = 0; last < sorted.size(); ++last) {
    window_sum += sorted[last];
    while (sorted[last] - sorted[first] >= window) window_sum -= sorted[first++];
    if (last - first + 1 > best_count) {
      best_count = last - first + 1;
      best_sum = window_sum;
    }
  }
  return best_sum / static_cast<double>(best_count);
}

bool PassesRatio(const BestTwoMatch& m, double ratio) {
  if (m.best_train < 0) return false;
  if (m.second_train < 0) return true;
  return m.best_distance < ratio * m.second_distance;
}

}  // namespace

const char* HeadingMatchingName(HeadingMatching matching) {
  switch (matching) {
    case HeadingMatching::kRatio: return "ratio";
    case HeadingMatching::kSymmetric: return "symmetric";
    case HeadingMatching::kMutual: return "mutual";
    case HeadingMatching::kMutualRatio: return "mutual-ratio";
  }
  return "unknown";
}

const char* VerticalCentreName(VerticalCentre centre) {
  switch (centre) {
    case VerticalCentre::kLevel: return "level";
    case VerticalCentre::kDensest: return "densest";
  }
  return "unknown";
}

bool ParseHeadingMatching(std::string_view name, HeadingMatching* matching) {
  for (HeadingMatching m : {HeadingMatching::kRatio, HeadingMatching::kSymmetric, HeadingMatching::kMutual,
                            HeadingMatching::kMutualRatio}) {
    if (name == HeadingMatchingName(m)) {
      *matching = m;
      return true;
    }
  }
  return false;
}

Status ShiftVoteOptions::Check() const {
  if (!(ratio > 0 && ratio <= 1)) return Status::InvalidArgument("shift vote: ratio must be in (0, 1]");
  if (!(window > 0 && window < 1e6)) return Status::InvalidArgument("shift vote: window must be > 0 px");
  if (!(vertical_limit > 0 && vertical_limit < 1e6)) {
    return Status::InvalidArgument("shift vote: vertical_limit must be > 0 px");
  }
  if (!(refine >= 0 && refine < 1e6)) return Status::InvalidArgument("shift vote: refine must be >= 0 px (0 = off)");
  if (!(image_weight >= 0 && image_weight < 1e6)) {
    return Status::InvalidArgument("shift vote: image_weight must be >= 0 (0 = features only)");
  }
  return Status::Ok();
}

std::vector<std::pair<int, int>> MatchForHeading(const Detected& a, const Detected& b,
                                                 const ShiftVoteOptions& options) {
  const HeadingMatching scheme = options.matching;
  const double ratio = options.ratio;
  const bool same_sign = options.same_sign;
  const bool by_sign = same_sign && !a.sign.empty() && !b.sign.empty();
  const std::vector<BestTwoMatch> ab = by_sign ? BestTwoSameSign(a, b) : BestTwo(a.descriptors, b.descriptors);
  const std::vector<BestTwoMatch> ba = by_sign ? BestTwoSameSign(b, a) : BestTwo(b.descriptors, a.descriptors);
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < static_cast<int>(ab.size()); ++i) {
    const int j = ab[i].best_train;
    if (j < 0) continue;
    const bool mutual = ba[j].best_train == i;
    switch (scheme) {
      case HeadingMatching::kRatio:
      case HeadingMatching::kSymmetric:
        if (PassesRatio(ab[i], ratio)) pairs.emplace_back(i, j);
        break;
      case HeadingMatching::kMutual:
        if (mutual) pairs.emplace_back(i, j);
        break;
      case HeadingMatching::kMutualRatio:
        if (mutual && PassesRatio(ab[i], ratio) && PassesRatio(ba[j], ratio)) pairs.emplace_back(i, j);
        break;
    }
  }
  if (scheme == HeadingMatching::kSymmetric) {
    for (int j = 0; j < static_cast<int>(ba.size()); ++j) {
      const int i = ba[j].best_train;
      if (i >= 0 && PassesRatio(ba[j], ratio) && ab[i].best_train != j) pairs.emplace_back(i, j);
    }
  }
  return pairs;
}

namespace {

// The median of the sorted votes within `radius` of `centre`, or centre.
double MedianNear(const std::vector<double>& sorted, double centre, double radius) {
  const auto lo = std::lower_bound(sorted.begin(), sorted.end(), centre - radius);
  const auto hi = std::upper_bound(sorted.begin(), sorted.end(), centre + radius);
  const auto n = static_cast<std::size_t>(hi - lo);
  if (n == 0) return centre;
  return n % 2 ? lo[n / 2] : 0.5 * (lo[n / 2 - 1] + lo[n / 2]);
}

// Feature votes and the whole-image curve on one 1-px grid of shifts.
double FusedShift(const std::vector<double>& sorted, const ShiftCurve& image, const ShiftVoteOptions& args) {
  double low = image.dx.front(), high = image.dx.back();
  if (!sorted.empty()) {
    low = std::min(low, sorted.front());
    high = std::max(high, sorted.back());
  }
  // Matches within window / 2 of each shift, counted once for both passes.
  const double half = args.window / 2;
  const double start = std::floor(low);
  std::vector<double> votes;
  for (double x = start; x <= high; x += 1) {
    votes.push_back(static_cast<double>(std::lower_bound(sorted.begin(), sorted.end(), x + half) -
                                        std::lower_bound(sorted.begin(), sorted.end(), x - half)));
  }
  const double most = std::max(1.0, *std::max_element(votes.begin(), votes.end()));
  double best = low, best_score = -1;
  for (std::size_t k = 0; k < votes.size(); ++k) {
    const double x = start + static_cast<double>(k);
    const double score = votes[k] / most + args.image_weight * image.At(x);
    if (score > best_score) {
      best_score = score;
      best = x;
    }
  }
  return args.refine > 0 ? MedianNear(sorted, best, args.refine) : best;
}

}  // namespace

double VerticalShiftCentre(const Detected& a, const Detected& b, const std::vector<std::pair<int, int>>& pairs,
                           const ShiftVoteOptions& args) {
  if (args.vertical_centre == VerticalCentre::kLevel || pairs.empty()) return 0;
  std::vector<double> dy;
  dy.reserve(pairs.size());
  for (const auto& [i, j] : pairs) dy.push_back(b.points[j].y - a.points[i].y);
  std::sort(dy.begin(), dy.end());
  return DensestWindowMean(dy, args.window);
}

void AppendVotes(const Detected& a, const Detected& b, const std::vector<std::pair<int, int>>& pairs,
                 const ShiftVoteOptions& args, std::vector<double>* dx) {
  const double centre = VerticalShiftCentre(a, b, pairs, args);
  for (const auto& [i, j] : pairs) {
    const cv::Point2f d = b.points[j] - a.points[i];
    if (std::abs(d.y - centre) < args.vertical_limit) dx->push_back(d.x);
  }
}

double EstimateShift(const Detected& a, const Detected& b, const std::vector<std::pair<int, int>>& pairs,
                     const ShiftVoteOptions& args, const ShiftCurve* image) {
  std::vector<double> dx;
  dx.reserve(pairs.size());
  AppendVotes(a, b, pairs, args, &dx);
  return EstimateShiftFromVotes(std::move(dx), args, image);
}

double EstimateShiftFromVotes(std::vector<double> dx, const ShiftVoteOptions& args, const ShiftCurve* image) {
  std::sort(dx.begin(), dx.end());
  if (args.image_weight > 0 && image != nullptr && !image->empty()) return FusedShift(dx, *image, args);
  if (dx.empty()) return std::nan("");
  const double mode = DensestWindowMean(dx, args.window);
  if (!(args.refine > 0)) return mode;
  return MedianNear(dx, mode, args.refine);
}

std::vector<BriefPattern> PatternEnsemble(const BriefPattern& first, int count, std::uint64_t seed_base) {
  std::vector<BriefPattern> out{first};
  for (int k = 1; k < count; ++k) out.push_back(RandomBriefPattern(seed_base + static_cast<std::uint64_t>(k)));
  return out;
}

Detected FromFeatureSet(const FeatureSet& features) {
  Detected out;
  out.descriptors = cv::Mat(static_cast<int>(features.size()), kBriefBytes, CV_8U);
  for (std::size_t i = 0; i < features.size(); ++i) {
    const Keypoint& k = features.keypoints[i];
    out.points.emplace_back(k.x, k.y);
    out.sign.push_back(k.laplacian);
    std::copy(features.descriptors[i].begin(), features.descriptors[i].end(),
              out.descriptors.ptr<std::uint8_t>(static_cast<int>(i)));
  }
  return out;
}

}  // namespace retrace

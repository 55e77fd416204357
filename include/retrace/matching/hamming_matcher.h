#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "retrace/features/keypoint.h"

namespace retrace {

// Distance reported where there is no candidate (an empty train set, or no
// second neighbour in a train set of one).
inline constexpr int kNoDistance = std::numeric_limits<int>::max();

// One query descriptor's match.
struct HammingMatch {
  int query = -1;
  int train = -1;              // -1 = none
  int distance = kNoDistance;  // bits that differ, 0 ... 256
};

// The nearest and second-nearest train descriptors of one query: what the
// distance-to-mean filter and Lowe's ratio test need. Ties go to the lower
// train index, as in cv::BFMatcher.
struct BestTwoMatch {
  int best_train = -1;
  int best_distance = kNoDistance;
  int second_train = -1;
  int second_distance = kNoDistance;
};

// Hamming distance between two BRIEF-32 descriptors.
int HammingDistance(const Descriptor& a, const Descriptor& b);

// Brute-force matcher over 256-bit descriptors. The train set is packed once
// (word-transposed, so that SIMD lanes hold different train descriptors) and
// then matched against any number of query sets: a route keyframe is packed
// when loaded, not every frame. SIMD with run-time dispatch (AVX-512
// VPOPCNTDQ, AVX2, SSE4, NEON/SVE, scalar); every path returns exactly what
// the scalar definition and cv::BFMatcher(NORM_HAMMING) return.
// Const methods are thread-safe; SetTrain is not.
class HammingMatcher {
 public:
  HammingMatcher() = default;
  explicit HammingMatcher(std::span<const Descriptor> train) { SetTrain(train); }

  void SetTrain(std::span<const Descriptor> train);
  int train_size() const { return train_size_; }
  // Train descriptor j, unpacked (the packed copy is the only one a caller
  // needs to keep).
  Descriptor train_descriptor(int j) const;

  // out[q] = nearest and second-nearest train descriptors of query[q].
  void MatchBestTwo(std::span<const Descriptor> query, std::vector<BestTwoMatch>* out) const;

  // The k nearest train descriptors of each query, nearest first, ties by
  // lower index: out[q * k + r] is rank r of query q (train = -1 when the
  // train set has fewer than k).
  void MatchKnn(std::span<const Descriptor> query, int k, std::vector<HammingMatch>* out) const;

 private:
  std::vector<std::uint64_t> packed_;  // 4 rows (one per 64-bit word) of padded_size_
  std::size_t padded_size_ = 0;
  int train_size_ = 0;
};

// Mutual (cross-checked) nearest neighbours: query q and train t are kept
// when t is q's nearest and q is t's nearest. One match per kept query, in
// query order.
void MatchMutual(std::span<const Descriptor> query, std::span<const Descriptor> train, std::vector<HammingMatch>* out);

// Name of the SIMD target the matcher runs on this CPU ("AVX3_DL", "AVX2", ...).
const char* MatcherSimdTarget();

}  // namespace retrace

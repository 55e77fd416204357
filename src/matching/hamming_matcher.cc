#include "retrace/matching/hamming_matcher.h"

#include <algorithm>
#include <bit>
#include <cstring>

#include "src/matching/hamming_kernels.h"

namespace retrace {

int HammingDistance(const Descriptor& a, const Descriptor& b) {
  int distance = 0;
  for (int w = 0; w < 4; ++w) {
    std::uint64_t x, y;
    std::memcpy(&x, a.data() + 8 * w, 8);
    std::memcpy(&y, b.data() + 8 * w, 8);
    distance += std::popcount(x ^ y);
  }
  return distance;
}

void HammingMatcher::SetTrain(std::span<const Descriptor> train) {
  train_size_ = static_cast<int>(train.size());
  const std::size_t align = internal::kPackAlignment;
  padded_size_ = (train.size() + align - 1) / align * align;
  // Padding stays zero; the kernels mask it out by index.
  packed_.assign(4 * padded_size_, 0);
  for (std::size_t j = 0; j < train.size(); ++j) {
    for (int w = 0; w < 4; ++w) {
      std::uint64_t word;
      std::memcpy(&word, train[j].data() + 8 * w, 8);
      packed_[static_cast<std::size_t>(w) * padded_size_ + j] = word;
    }
  }
}

Descriptor HammingMatcher::train_descriptor(int j) const {
  Descriptor d{};
  if (j < 0 || j >= train_size_) return d;
  for (int w = 0; w < 4; ++w) {
    const std::uint64_t word = packed_[static_cast<std::size_t>(w) * padded_size_ + static_cast<std::size_t>(j)];
    std::memcpy(d.data() + 8 * w, &word, 8);
  }
  return d;
}

void HammingMatcher::MatchBestTwo(std::span<const Descriptor> query, std::vector<BestTwoMatch>* out) const {
  out->resize(query.size());
  if (query.empty()) return;
  if (train_size_ == 0) {
    std::fill(out->begin(), out->end(), BestTwoMatch{});
    return;
  }
  internal::BestTwo(packed_.data(), padded_size_, static_cast<std::size_t>(train_size_), query.data(), query.size(),
                    out->data());
}

void HammingMatcher::MatchKnn(std::span<const Descriptor> query, int k, std::vector<HammingMatch>* out) const {
  const std::size_t kk = static_cast<std::size_t>(std::max(k, 0));
  out->assign(query.size() * kk, HammingMatch{});
  if (kk == 0 || train_size_ == 0) {
    for (std::size_t q = 0; q < query.size(); ++q) {
      for (std::size_t r = 0; r < kk; ++r) (*out)[q * kk + r].query = static_cast<int>(q);
    }
    return;
  }
  const auto n = static_cast<std::size_t>(train_size_);
  std::vector<std::uint16_t> distances(n);
  std::vector<std::uint64_t> keys(n);  // (distance, index), ordered like BFMatcher
  const std::size_t keep = std::min(kk, n);
  for (std::size_t q = 0; q < query.size(); ++q) {
    internal::DistanceRow(packed_.data(), padded_size_, n, query[q], distances.data());
    for (std::size_t j = 0; j < n; ++j) keys[j] = (static_cast<std::uint64_t>(distances[j]) << 32) | j;
    std::partial_sort(keys.begin(), keys.begin() + static_cast<std::ptrdiff_t>(keep), keys.end());
    for (std::size_t r = 0; r < kk; ++r) {
      HammingMatch& m = (*out)[q * kk + r];
      m.query = static_cast<int>(q);
      if (r < keep) {
        m.train = static_cast<int>(keys[r] & 0xffffffffu);
        m.distance = static_cast<int>(keys[r] >> 32);
      }
    }
  }
}

void MatchMutual(std::span<const Descriptor> query, std::span<const Descriptor> train, std::vector<HammingMatch>* out) {
  out->clear();
  if (query.empty() || train.empty()) return;
  std::vector<BestTwoMatch> forward, backward;
  HammingMatcher(train).MatchBestTwo(query, &forward);
  HammingMatcher(query).MatchBestTwo(train, &backward);
  for (std::size_t q = 0; q < query.size(); ++q) {
    const int t = forward[q].best_train;
    if (t >= 0 && backward[static_cast<std::size_t>(t)].best_train == static_cast<int>(q)) {
      out->push_back({static_cast<int>(q), t, forward[q].best_distance});
    }
  }
}

const char* MatcherSimdTarget() { return internal::HammingSimdTarget(); }

}  // namespace retrace

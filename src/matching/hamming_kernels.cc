// Hamming matching loops. Highway gives one source for AVX-512 (with
// VPOPCNTDQ on AVX3_DL), AVX2, SSE4, NEON/SVE and scalar. cv::BFMatcher
// compares one pair at a time; here SIMD lanes hold different train
// descriptors and several queries share every load.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "src/matching/hamming_kernels.cc"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include <cstring>

#include "src/matching/hamming_kernels.h"

HWY_BEFORE_NAMESPACE();
namespace retrace::internal {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

inline std::uint64_t Word(const Descriptor& d, int w) {
  std::uint64_t v;
  std::memcpy(&v, d.data() + 8 * w, sizeof(v));
  return v;
}

// A candidate is ordered by (distance, train index) packed into one 64-bit
// key: distance in the high half, index in the low half. Then "best" and
// "second best" are just Min/Max of keys, ties go to the lower index as in
// cv::BFMatcher, and no compare-and-blend is needed.
constexpr std::uint64_t kNoKey = ~std::uint64_t{0};

template <int kQueries>
void BestTwoBlock(const std::uint64_t* packed, std::size_t stride, std::size_t n, const Descriptor* queries,
                  BestTwoMatch* out) {
  const hn::ScalableTag<std::uint64_t> d;
  const std::size_t lanes = hn::Lanes(d);
  using V = hn::Vec<decltype(d)>;
  V q[kQueries][4];
  V best[kQueries], second[kQueries];
  for (int i = 0; i < kQueries; ++i) {
    for (int w = 0; w < 4; ++w) q[i][w] = hn::Set(d, Word(queries[i], w));
    best[i] = hn::Set(d, kNoKey);
    second[i] = hn::Set(d, kNoKey);
  }
  auto index = hn::Iota(d, 0);
  const auto step = hn::Set(d, static_cast<std::uint64_t>(lanes));
  const auto none = hn::Set(d, kNoKey);
  for (std::size_t j = 0; j < n; j += lanes) {
    const auto t0 = hn::LoadU(d, packed + j);
    const auto t1 = hn::LoadU(d, packed + stride + j);
    const auto t2 = hn::LoadU(d, packed + 2 * stride + j);
    const auto t3 = hn::LoadU(d, packed + 3 * stride + j);
    // Lanes past n hold padding; they must never win.
    const auto valid = hn::FirstN(d, n - j);
    for (int i = 0; i < kQueries; ++i) {
      const auto distance =
          hn::Add(hn::Add(hn::PopulationCount(hn::Xor(t0, q[i][0])), hn::PopulationCount(hn::Xor(t1, q[i][1]))),
                  hn::Add(hn::PopulationCount(hn::Xor(t2, q[i][2])), hn::PopulationCount(hn::Xor(t3, q[i][3]))));
      const auto key = hn::IfThenElse(valid, hn::Or(hn::ShiftLeft<32>(distance), index), none);
      second[i] = hn::Min(second[i], hn::Max(best[i], key));
      best[i] = hn::Min(best[i], key);
    }
    index = hn::Add(index, step);
  }
  HWY_ALIGN std::uint64_t best_lanes[hn::MaxLanes(d)];
  HWY_ALIGN std::uint64_t second_lanes[hn::MaxLanes(d)];
  for (int i = 0; i < kQueries; ++i) {
    hn::Store(best[i], d, best_lanes);
    hn::Store(second[i], d, second_lanes);
    // The overall second is the smallest of every lane's second and every
    // lane's best except the winner.
    std::size_t winner = 0;
    for (std::size_t l = 1; l < lanes; ++l) {
      if (best_lanes[l] < best_lanes[winner]) winner = l;
    }
    std::uint64_t runner_up = kNoKey;
    for (std::size_t l = 0; l < lanes; ++l) {
      runner_up = std::min(runner_up, second_lanes[l]);
      if (l != winner) runner_up = std::min(runner_up, best_lanes[l]);
    }
    BestTwoMatch& m = out[i];
    m = BestTwoMatch{};
    if (best_lanes[winner] != kNoKey) {
      m.best_distance = static_cast<int>(best_lanes[winner] >> 32);
      m.best_train = static_cast<int>(best_lanes[winner] & 0xffffffffu);
    }
    if (runner_up != kNoKey) {
      m.second_distance = static_cast<int>(runner_up >> 32);
      m.second_train = static_cast<int>(runner_up & 0xffffffffu);
    }
  }
}

void BestTwoImpl(const std::uint64_t* packed, std::size_t stride, std::size_t n, const Descriptor* queries,
                 std::size_t query_count, BestTwoMatch* out) {
  std::size_t q = 0;
  for (; q + 4 <= query_count; q += 4) BestTwoBlock<4>(packed, stride, n, queries + q, out + q);
  for (; q < query_count; ++q) BestTwoBlock<1>(packed, stride, n, queries + q, out + q);
}

void DistanceRowImpl(const std::uint64_t* packed, std::size_t stride, std::size_t n, const Descriptor& query,
                     std::uint16_t* distances) {
  const hn::ScalableTag<std::uint64_t> d;
  const std::size_t lanes = hn::Lanes(d);
  const auto q0 = hn::Set(d, Word(query, 0)), q1 = hn::Set(d, Word(query, 1));
  const auto q2 = hn::Set(d, Word(query, 2)), q3 = hn::Set(d, Word(query, 3));
  HWY_ALIGN std::uint64_t lane_values[hn::MaxLanes(d)];
  for (std::size_t j = 0; j < n; j += lanes) {
    const auto distance = hn::Add(hn::Add(hn::PopulationCount(hn::Xor(hn::LoadU(d, packed + j), q0)),
                                          hn::PopulationCount(hn::Xor(hn::LoadU(d, packed + stride + j), q1))),
                                  hn::Add(hn::PopulationCount(hn::Xor(hn::LoadU(d, packed + 2 * stride + j), q2)),
                                          hn::PopulationCount(hn::Xor(hn::LoadU(d, packed + 3 * stride + j), q3))));
    hn::Store(distance, d, lane_values);
    for (std::size_t l = 0; l < lanes && j + l < n; ++l) {
      distances[j + l] = static_cast<std::uint16_t>(lane_values[l]);
    }
  }
}

std::int64_t MatcherTargetImpl() { return HWY_TARGET; }

}  // namespace HWY_NAMESPACE
}  // namespace retrace::internal
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace retrace::internal {

HWY_EXPORT(BestTwoImpl);
HWY_EXPORT(DistanceRowImpl);
HWY_EXPORT(MatcherTargetImpl);

void BestTwo(const std::uint64_t* packed, std::size_t stride, std::size_t n, const Descriptor* queries,
             std::size_t query_count, BestTwoMatch* out) {
  HWY_DYNAMIC_DISPATCH(BestTwoImpl)(packed, stride, n, queries, query_count, out);
}

void DistanceRow(const std::uint64_t* packed, std::size_t stride, std::size_t n, const Descriptor& query,
                 std::uint16_t* distances) {
  HWY_DYNAMIC_DISPATCH(DistanceRowImpl)(packed, stride, n, query, distances);
}

void BestTwoScalar(const Descriptor* train, std::size_t n, const Descriptor* queries, std::size_t query_count,
                   BestTwoMatch* out) {
  for (std::size_t q = 0; q < query_count; ++q) {
    BestTwoMatch m;
    for (std::size_t j = 0; j < n; ++j) {
      const int distance = HammingDistance(queries[q], train[j]);
      if (distance < m.best_distance) {
        m.second_distance = m.best_distance;
        m.second_train = m.best_train;
        m.best_distance = distance;
        m.best_train = static_cast<int>(j);
      } else if (distance < m.second_distance) {
        m.second_distance = distance;
        m.second_train = static_cast<int>(j);
      }
    }
    out[q] = m;
  }
}

const char* HammingSimdTarget() { return hwy::TargetName(HWY_DYNAMIC_DISPATCH(MatcherTargetImpl)()); }

}  // namespace retrace::internal
#endif  // HWY_ONCE

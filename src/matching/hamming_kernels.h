#pragma once

// Internal: the Hamming matching loops (hamming_kernels.cc), compiled for
// every SIMD target Highway knows and dispatched at run time.

#include <cstddef>
#include <cstdint>

#include "retrace/features/keypoint.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace::internal {

// Train descriptors as 4 rows of 64-bit words: word w of descriptor j at
// packed[w * stride + j]. stride is a multiple of kPackAlignment so that
// whole vectors can be read past n; those lanes are masked by index.
inline constexpr std::size_t kPackAlignment = 32;  // lanes of the widest vector (SVE 2048)

// Best and second-best of every query against the n packed descriptors.
void BestTwo(const std::uint64_t* packed, std::size_t stride, std::size_t n, const Descriptor* queries,
             std::size_t query_count, BestTwoMatch* out);

// distances[j] = Hamming(query, train j) for j < n.
void DistanceRow(const std::uint64_t* packed, std::size_t stride, std::size_t n, const Descriptor& query,
                 std::uint16_t* distances);

// Scalar reference of BestTwo, straight from the definition.
void BestTwoScalar(const Descriptor* train, std::size_t n, const Descriptor* queries, std::size_t query_count,
                   BestTwoMatch* out);

const char* HammingSimdTarget();

}  // namespace retrace::internal

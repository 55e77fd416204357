#pragma once

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "retrace/core/statistics.h"

namespace retrace::cli {

// Median wall time of `runs` calls after three warm-up calls (buffers,
// caches, SIMD dispatch).
template <class F>
double MedianMs(int runs, F&& body) {
  for (int i = 0; i < 3; ++i) body();
  std::vector<double> times;
  times.reserve(static_cast<std::size_t>(runs));
  for (int i = 0; i < runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    body();
    times.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  return Median(std::move(times));
}

// The shared data folder: $RETRACE_SHARED_DATA, else ../shared/data.
inline std::string SharedDataDir() {
  const char* env = std::getenv("RETRACE_SHARED_DATA");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string("../shared/data");
}

}  // namespace retrace::cli

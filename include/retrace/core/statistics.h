#pragma once

#include <algorithm>
#include <vector>

namespace retrace {

// The middle element (the upper one of an even count); 0 for no values.
// Takes a copy: the caller's order is kept.
inline double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2), values.end());
  return values[values.size() / 2];
}

}  // namespace retrace

#include "retrace/core/process_memory.h"

#include <cstring>
#include <memory>

#include <gtest/gtest.h>

namespace retrace {
namespace {

TEST(PeakResidentMb, GrowsWithMemoryTouched) {
  const double before = PeakResidentMb();
  ASSERT_GT(before, 0) << "no /proc/self/status on this system";
  constexpr std::size_t kBytes = 64u << 20;
  auto block = std::make_unique<char[]>(kBytes);
  std::memset(block.get(), 1, kBytes);  // resident only once written
  const double after = PeakResidentMb();
  EXPECT_GE(after - before, 48) << before << " MB -> " << after << " MB";
  EXPECT_EQ(block[kBytes / 2], 1);
}

}  // namespace
}  // namespace retrace

#include "retrace/core/parallel_for.h"

#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace retrace {
namespace {

TEST(ParallelFor, RunsEveryIndexOnceWhateverTheThreadCount) {
  for (int threads : {1, 2, 3, 7, 64}) {
    for (int count : {0, 1, 2, 5, 13}) {
      std::vector<int> runs(static_cast<std::size_t>(count), 0);
      ParallelFor(count, threads, [&](int i) { ++runs[static_cast<std::size_t>(i)]; });
      for (int i = 0; i < count; ++i)
        EXPECT_EQ(runs[static_cast<std::size_t>(i)], 1) << threads << " threads, " << count;
    }
  }
}

TEST(ParallelFor, UsesAnotherThreadForTheSecondShare) {
  std::mutex mutex;
  std::set<std::thread::id> ids;
  ParallelFor(2, 2, [&](int) {
    std::lock_guard<std::mutex> lock(mutex);
    ids.insert(std::this_thread::get_id());
  });
  EXPECT_EQ(ids.size(), 2u);
  EXPECT_EQ(ids.count(std::this_thread::get_id()), 1u);
}

TEST(ParallelFor, NoThreadsMeansTheCallerDoesItAll) {
  std::set<std::thread::id> ids;
  ParallelFor(4, 0, [&](int) { ids.insert(std::this_thread::get_id()); });
  ASSERT_EQ(ids.size(), 1u);
  EXPECT_EQ(*ids.begin(), std::this_thread::get_id());
}

}  // namespace
}  // namespace retrace

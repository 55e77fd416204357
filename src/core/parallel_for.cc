#include "retrace/core/parallel_for.h"

#include <algorithm>
#include <future>
#include <system_error>
#include <vector>

namespace retrace {

void ParallelFor(int count, int threads, const std::function<void(int)>& work) {
  if (count <= 0) return;
  const int shares = std::clamp(threads, 1, count);
  const auto run_share = [&](int share) {
    const int begin = share * count / shares;
    const int end = (share + 1) * count / shares;
    for (int i = begin; i < end; ++i) work(i);
  };
  std::vector<std::future<void>> started;
  std::vector<int> inline_shares = {0};
  for (int share = 1; share < shares; ++share) {
    try {
      started.push_back(std::async(std::launch::async, run_share, share));
    } catch (const std::system_error&) {
      inline_shares.push_back(share);  // no thread to be had: the caller does it
    }
  }
  for (int share : inline_shares) run_share(share);
  for (std::future<void>& f : started) f.get();
}

}  // namespace retrace

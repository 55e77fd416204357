#pragma once

#include <functional>

namespace retrace {

// Runs work(i) for every i in [0, count) on up to `threads` threads, the
// caller's included, each taking a contiguous share. Returns when all are
// done. A share whose thread cannot be started runs on the caller's. The
// shares must touch disjoint state; work must not throw.
//
// std::async rather than a pool: a repeat step splits a handful of
// keyframes once a frame, where starting a thread (tens of microseconds)
// is small next to the share it takes (docs/teach_repeat.md).
void ParallelFor(int count, int threads, const std::function<void(int)>& work);

}  // namespace retrace

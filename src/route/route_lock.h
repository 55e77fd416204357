#pragma once

#include <string>

#include "retrace/core/status.h"

namespace retrace::internal {

// One writer per route file: an exclusive flock(2) on the route file
// itself, taken before anything is written or removed, so that a second
// teach into the same file fails at once, naming the process that holds
// it, instead of unlinking the first's file. flock and SQLite's own fcntl
// locks are independent on Linux, and the kernel drops a flock when its
// holder dies (kill -9 leaves no stale lock). Creates the file (empty)
// when it does not exist; Release removes it again if nothing was written.
class RouteFileLock {
 public:
  RouteFileLock() = default;
  ~RouteFileLock() { Release(); }
  RouteFileLock(const RouteFileLock&) = delete;
  RouteFileLock& operator=(const RouteFileLock&) = delete;

  Status Acquire(const std::string& path);
  void Release();
  bool held() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  // Empties the locked file (an existing route being replaced).
  Status Truncate();

 private:
  int fd_ = -1;
  std::string path_;
  bool created_ = false;
};

}  // namespace retrace::internal

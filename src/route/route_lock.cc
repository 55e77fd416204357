#include "src/route/route_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace retrace::internal {
namespace {

// Who holds a flock on the file behind `fd`, from /proc/locks (proc(5):
// "id: FLOCK ADVISORY WRITE pid major:minor:inode start end").
std::string Holder(int fd) {
  struct stat st {};
  if (fstat(fd, &st) != 0) return "another process";
  std::ifstream locks("/proc/locks");
  std::string line;
  while (std::getline(locks, line)) {
    std::istringstream fields(line);
    std::string id, kind, mode, access, pid, file;
    fields >> id >> kind >> mode >> access >> pid >> file;
    // Major and minor are printed with leading zeros: compare their values.
    if (kind == "FLOCK") {
      unsigned major_id = 0, minor_id = 0;
      unsigned long inode = 0;
      if (std::sscanf(file.c_str(), "%x:%x:%lu", &major_id, &minor_id, &inode) == 3 && major_id == major(st.st_dev) &&
          minor_id == minor(st.st_dev) && inode == st.st_ino) {
        return "process " + pid;
      }
    }
  }
  return "another process";
}

}  // namespace

Status RouteFileLock::Acquire(const std::string& path) {
  Release();
  struct stat before {};
  const bool existed = ::stat(path.c_str(), &before) == 0;
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Status::IoError("cannot open " + path + " for writing: " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const std::string holder = Holder(fd);
    ::close(fd);
    return Status::FailedPrecondition(path + " is being written by " + holder +
                                      " (a teach in progress); wait for it to finish or choose another name");
  }
  fd_ = fd;
  path_ = path;
  created_ = !existed;
  return Status::Ok();
}

Status RouteFileLock::Truncate() {
  if (fd_ < 0) return Status::FailedPrecondition("route lock: not held");
  if (::ftruncate(fd_, 0) != 0) return Status::IoError("cannot empty " + path_ + ": " + std::strerror(errno));
  return Status::Ok();
}

void RouteFileLock::Release() {
  if (fd_ < 0) return;
  struct stat st {};
  // A file this lock created and nothing wrote is no route: leave none.
  if (created_ && ::fstat(fd_, &st) == 0 && st.st_size == 0) ::unlink(path_.c_str());
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
  fd_ = -1;
  path_.clear();
  created_ = false;
}

}  // namespace retrace::internal

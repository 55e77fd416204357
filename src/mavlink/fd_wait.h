#pragma once

// What the UDP and serial transports share: waiting for a descriptor.

#include <poll.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>

#include "retrace/core/status.h"

namespace retrace::mavlink::internal {

inline std::string ErrnoText() { return std::strerror(errno); }

// Waits up to `timeout` for `fd` to have something to read. `*events` is
// poll(2)'s revents, 0 on a timeout or a signal (neither is an error).
inline Status WaitReadable(int fd, std::chrono::milliseconds timeout, const std::string& url, short* events) {
  pollfd wait{fd, POLLIN, 0};
  const int ready = poll(&wait, 1, static_cast<int>(timeout.count()));
  *events = ready > 0 ? wait.revents : 0;
  if (ready < 0 && errno != EINTR) return Status::IoError(url + ": " + ErrnoText());
  return Status::Ok();
}

}  // namespace retrace::mavlink::internal

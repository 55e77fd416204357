#pragma once

// Runs copies of a command line in parallel (`retrace sim batch --jobs N`):
// one process per job, so each simulated flight has its own EGL context and
// a crash of one is a failed row, not a lost batch.

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace retrace::cli {

struct ChildJob {
  std::vector<std::string> argv;  // argv[0]: the program's path
  std::string log_path;           // the child's stderr goes here
};

struct ChildOutcome {
  int exit_code = -1;  // -1: did not start or died on a signal (see `error`)
  std::string error;
};

// At most `parallel` jobs at once; every line a child prints on stdout is
// handed to `on_line(job, line)` as it arrives.
std::vector<ChildOutcome> RunChildJobs(const std::vector<ChildJob>& jobs, int parallel,
                                       const std::function<void(std::size_t job, const std::string& line)>& on_line);

}  // namespace retrace::cli

#include "apps/retrace/child_jobs.h"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>

extern char** environ;

namespace retrace::cli {
namespace {

struct Running {
  std::size_t job = 0;
  pid_t pid = -1;
  int out = -1;  // read end of the child's stdout
  std::string partial;
};

// posix_spawn rather than fork: the parent may hold threads (a progress
// bar) and no child should inherit their locks.
bool Spawn(const ChildJob& job, Running* running, std::string* error) {
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) {
    *error = std::string("pipe: ") + std::strerror(errno);
    return false;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, job.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (const std::string& arg : job.argv) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  const int rc = posix_spawn(&running->pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fds[1]);
  if (rc != 0) {
    close(pipe_fds[0]);
    *error = "cannot start " + job.argv[0] + ": " + std::strerror(rc);
    return false;
  }
  running->out = pipe_fds[0];
  return true;
}

// Reads what is there; false once the child closed its stdout.
bool Drain(Running* running, const std::function<void(std::size_t, const std::string&)>& on_line) {
  char buffer[4096];
  const ssize_t got = read(running->out, buffer, sizeof buffer);
  if (got < 0 && (errno == EINTR || errno == EAGAIN)) return true;
  if (got <= 0) {
    if (!running->partial.empty()) on_line(running->job, running->partial);
    running->partial.clear();
    return false;
  }
  running->partial.append(buffer, static_cast<std::size_t>(got));
  std::size_t newline;
  while ((newline = running->partial.find('\n')) != std::string::npos) {
    on_line(running->job, running->partial.substr(0, newline));
    running->partial.erase(0, newline + 1);
  }
  return true;
}

ChildOutcome Reap(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  ChildOutcome outcome;
  if (WIFEXITED(status)) {
    outcome.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    outcome.error = std::string("died on signal ") + strsignal(WTERMSIG(status));
  }
  return outcome;
}

}  // namespace

std::vector<ChildOutcome> RunChildJobs(const std::vector<ChildJob>& jobs, int parallel,
                                       const std::function<void(std::size_t, const std::string&)>& on_line) {
  std::vector<ChildOutcome> outcomes(jobs.size());
  std::vector<Running> running;
  std::size_t next = 0;
  while (next < jobs.size() || !running.empty()) {
    while (next < jobs.size() && static_cast<int>(running.size()) < std::max(parallel, 1)) {
      Running child;
      child.job = next;
      std::string error;
      if (Spawn(jobs[next], &child, &error)) {
        running.push_back(child);
      } else {
        outcomes[next].error = error;
      }
      ++next;
    }
    if (running.empty()) continue;
    std::vector<pollfd> waits;
    for (const Running& child : running) waits.push_back({child.out, POLLIN, 0});
    if (poll(waits.data(), waits.size(), 1000) < 0 && errno != EINTR) break;
    for (std::size_t i = running.size(); i-- > 0;) {
      if (waits[i].revents == 0) continue;
      if (Drain(&running[i], on_line)) continue;
      close(running[i].out);
      outcomes[running[i].job] = Reap(running[i].pid);
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(i));
    }
  }
  return outcomes;
}

}  // namespace retrace::cli

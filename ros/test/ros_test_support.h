// A private ROS graph for one test process: rosmaster on a free loopback
// port, child processes that are always stopped, and a temporary folder.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace retrace::ros_test {

// A child process (argv[0] is a path), stopped with SIGINT, then SIGKILL
// after `grace_s`, when Stop() is called or the object goes away.
class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  bool Start(const std::vector<std::string>& argv, const std::string& log_path);
  // Exit status as waitpid reports it, or -1 if it had to be killed.
  int Stop(double grace_s = 5);
  bool running();

 private:
  pid_t pid_ = -1;
};

// Starts rosmaster once per process on a free port, points ROS_MASTER_URI
// there, and calls ros::init. Returns "" or what went wrong.
std::string StartPrivateGraph(const std::string& rosmaster, const std::string& folder);
void StopPrivateGraph();

}  // namespace retrace::ros_test

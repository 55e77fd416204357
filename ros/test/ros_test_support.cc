#include "ros/test/ros_test_support.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <thread>

#include <ros/ros.h>

namespace retrace::ros_test {
namespace {

int FreePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof address;
  int port = -1;
  if (bind(s, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0 &&
      getsockname(s, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
    port = ntohs(address.sin_port);
  }
  close(s);
  return port;
}

std::unique_ptr<ChildProcess>& Master() {
  static std::unique_ptr<ChildProcess> master;
  return master;
}

}  // namespace

ChildProcess::~ChildProcess() { Stop(); }

bool ChildProcess::Start(const std::vector<std::string>& argv, const std::string& log_path) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_ = fork();
  if (pid_ == 0) {
    const int log = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (log >= 0) {
      dup2(log, STDOUT_FILENO);
      dup2(log, STDERR_FILENO);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  return pid_ > 0;
}

bool ChildProcess::running() {
  if (pid_ <= 0) return false;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) {
    pid_ = -1;
    return false;
  }
  return true;
}

int ChildProcess::Stop(double grace_s) {
  if (pid_ <= 0) return 0;
  kill(pid_, SIGINT);
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return status;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid_, SIGKILL);
  waitpid(pid_, &status, 0);
  pid_ = -1;
  return -1;
}

std::string StartPrivateGraph(const std::string& rosmaster, const std::string& folder) {
  if (Master()) return "";
  if (rosmaster.empty() || access(rosmaster.c_str(), X_OK) != 0) return "no rosmaster (install python3-rosmaster)";
  const int port = FreePort();
  if (port <= 0) return "no free loopback port";
  const std::string uri = "http://127.0.0.1:" + std::to_string(port);
  setenv("ROS_MASTER_URI", uri.c_str(), 1);
  setenv("ROS_IP", "127.0.0.1", 1);
  setenv("ROS_HOME", folder.c_str(), 1);
  setenv("ROS_LOG_DIR", folder.c_str(), 1);
  Master() = std::make_unique<ChildProcess>();
  if (!Master()->Start({rosmaster, "--core", "-p", std::to_string(port), "-w", "3"}, folder + "/rosmaster.log")) {
    return "rosmaster did not start";
  }
  int argc = 0;
  ros::init(argc, nullptr, "retrace_ros_test", ros::init_options::AnonymousName | ros::init_options::NoSigintHandler);
  // Started explicitly: otherwise the node shuts down whenever its last
  // NodeHandle goes (ros::service::call makes and drops one).
  ros::start();
  for (int i = 0; i < 200; ++i) {  // up to 10 s for the master to answer
    if (ros::master::check()) return "";
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return "rosmaster did not answer on " + uri + " (see " + folder + "/rosmaster.log)";
}

void StopPrivateGraph() {
  if (ros::isStarted()) {
    ros::shutdown();
    ros::waitForShutdown();
  }
  if (Master()) Master()->Stop();
  Master().reset();
}

}  // namespace retrace::ros_test

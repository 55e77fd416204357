// scripted-autopilot URL SECONDS REPORT: serves a standing PX4 (see
// src/testing/scripted_autopilot.h) on URL for SECONDS or until SIGTERM,
// then writes the set-points and companion heartbeats it received to REPORT
// as JSON. For the CLI's `retrace fly` test.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "src/testing/scripted_autopilot.h"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void Stop(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: scripted-autopilot URL SECONDS REPORT\n");
    return 2;
  }
  retrace::testing::ScriptedAutopilot autopilot(argv[1]);
  if (!autopilot.opened()) {
    std::fprintf(stderr, "scripted-autopilot: cannot open %s\n", argv[1]);
    return 1;
  }
  std::signal(SIGTERM, Stop);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::atof(argv[2]));
  while (!g_stop && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::ofstream(argv[3]) << "{\"setpoints\": " << autopilot.setpoints_in_offboard()
                         << ", \"heartbeats\": " << autopilot.heartbeats_heard() << "}\n";
  return 0;
}

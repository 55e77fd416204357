#include "retrace/core/process_memory.h"

#include <fstream>
#include <string>

namespace retrace {

double PeakResidentMb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  }
  return -1;
}

}  // namespace retrace

// Small helpers shared by the fem benchmarks.
#pragma once

#include <fstream>
#include <string>

namespace pliant::fem::bench {

/// Peak resident set size of this process (MB), from /proc/self/status VmHWM.
inline double PeakRssMb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6)) / 1024.0;
  return -1;
}

}  // namespace pliant::fem::bench

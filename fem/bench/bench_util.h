// Small helpers shared by the fem benchmarks.
#pragma once

#include <ctime>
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

/// CPU time of this process (s): what the single-threaded figures are measured in, because
/// the shared 2-core machine's wall clock includes other users' load.
inline double ProcessCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

}  // namespace pliant::fem::bench

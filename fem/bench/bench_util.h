// Small helpers shared by the fem benchmarks.
#pragma once

#include <ctime>
#include <fstream>
#include <string>

#include "pliant/fem/implicit_euler.h"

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

/// Time split of `steps` implicit-Euler steps, summed from the solver's step reports (s).
struct EulerRun {
  double force = 0, assembly = 0, solve = 0;  ///< s, summed over the steps
  double cpu = 0;                             ///< s, process CPU time of the whole run
  long linear_iterations = 0;
};

/// Runs `steps` steps of `solver` from `state` (advanced in place), timing each phase.
inline EulerRun RunEulerSteps(ImplicitEulerSolver& solver, SoftBodyState& state, int steps) {
  EulerRun run;
  const double cpu0 = ProcessCpuSeconds();
  for (int step = 0; step < steps; ++step) {
    const StepReport r = solver.Step(state);
    run.force += r.force_seconds;
    run.assembly += r.assembly_seconds;
    run.solve += r.solve_seconds;
    run.linear_iterations += r.linear_iterations;
  }
  run.cpu = ProcessCpuSeconds() - cpu0;
  return run;
}

}  // namespace pliant::fem::bench

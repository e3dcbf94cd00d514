// SOFA's cantilever.scn (7350 tets, implicit Euler, CG 25 iterations), 1000 steps per run.
// Prints steps/s, the split force/assembly/solve, the final state against SOFA's, peak memory.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "pliant/fem/sofa_scenes.h"

namespace pliant::fem {
namespace {

long PeakRssKb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

void BM_SofaCantilever(benchmark::State& bench, FemMethod method) {
  for (auto _ : bench) {
    bench.PauseTiming();
    SofaScene scene = MakeSofaCantilever(method);
    ImplicitEulerSolver solver(*scene.body, scene.euler);
    SoftBodyState state = scene.body->RestState();
    double force = 0, assembly = 0, solve = 0;
    long iterations = 0;
    bench.ResumeTiming();
    for (int step = 0; step < 1000; ++step) {
      const StepReport r = solver.Step(state);
      force += r.force_seconds;
      assembly += r.assembly_seconds;
      solve += r.solve_seconds;
      iterations += r.linear_iterations;
    }
    bench.PauseTiming();
    const Eigen::VectorXd u = state.x - scene.body->fem().rest_positions();
    double max_u = 0, mean_u = 0;
    for (int i = 0; i < scene.body->num_nodes(); ++i) {
      const double n = u.segment<3>(3 * i).norm();
      max_u = std::max(max_u, n);
      mean_u += n / scene.body->num_nodes();
    }
    const Vec3 tip = state.x.segment<3>(3 * scene.tracked_node);
    bench.counters["steps_per_s"] = 1000 / (force + assembly + solve);
    bench.counters["force_ms"] = force;
    bench.counters["assembly_ms"] = assembly;
    bench.counters["solve_ms"] = solve;
    bench.counters["cg_iter"] = iterations / 1000.0;
    bench.counters["peak_rss_MB"] = PeakRssKb() / 1024.0;
    std::printf("%s: tip (%.8f %.8f %.8f) [SOFA 4.59849967 34.5572031 -22.6027094], max|u| %.7f "
                "[28.1370718], mean|u| %.7f [12.5093502]\n",
                std::string(FemMethodName(method)).c_str(), tip.x(), tip.y(), tip.z(), max_u,
                mean_u);
    bench.ResumeTiming();
  }
}
BENCHMARK_CAPTURE(BM_SofaCantilever, large, FemMethod::kLarge)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SofaCantilever, polar, FemMethod::kPolar)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pliant::fem

BENCHMARK_MAIN();

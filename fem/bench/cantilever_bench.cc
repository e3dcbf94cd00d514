// SOFA's cantilever.scn (7350 tets, implicit Euler, CG 25 iterations), 1000 steps per run.
// Prints steps/s, the split force/assembly/solve, the final state against SOFA's, peak memory.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>

#include "bench_util.h"
#include "pliant/fem/sofa_scenes.h"

namespace pliant::fem {
namespace {

void BM_SofaCantilever(benchmark::State& bench, FemMethod method, bool jacobi = false,
                       int threads = 0) {
  for (auto _ : bench) {
    bench.PauseTiming();
    SofaScene scene = MakeSofaCantilever(method);
    scene.euler.jacobi = jacobi;
    scene.euler.num_threads = threads;  // 0: hardware_concurrency
    ImplicitEulerSolver solver(*scene.body, scene.euler);
    SoftBodyState state = scene.body->RestState();
    bench.ResumeTiming();
    const bench::EulerRun run = bench::RunEulerSteps(solver, state, 1000);
    bench.PauseTiming();
    const double force = run.force, assembly = run.assembly, solve = run.solve, cpu = run.cpu;
    const long iterations = run.linear_iterations;
    const Eigen::VectorXd u = state.x - scene.body->fem().rest_positions();
    double max_u = 0, mean_u = 0;
    for (int i = 0; i < scene.body->num_nodes(); ++i) {
      const double n = u.segment<3>(3 * i).norm();
      max_u = std::max(max_u, n);
      mean_u += n / scene.body->num_nodes();
    }
    const Vec3 tip = state.x.segment<3>(3 * scene.tracked_node);
    bench.counters["steps_per_s"] = 1000 / (force + assembly + solve);
    bench.counters["steps_per_s_cpu"] = 1000 / cpu;
    bench.counters["force_ms_per_step"] = force;  // seconds per 1000 steps = ms per step
    bench.counters["assembly_ms_per_step"] = assembly;
    bench.counters["solve_ms_per_step"] = solve;
    bench.counters["cg_iter"] = iterations / 1000.0;
    bench.counters["peak_rss_MB"] = bench::PeakRssMb();
    std::printf(
        "%s: tip (%.8f %.8f %.8f) [SOFA 4.59849967 34.5572031 -22.6027094], max|u| %.7f "
        "[28.1370718], mean|u| %.7f [12.5093502]\n",
        std::string(FemMethodName(method)).c_str(), tip.x(), tip.y(), tip.z(), max_u, mean_u);
    bench.ResumeTiming();
  }
}
BENCHMARK_CAPTURE(BM_SofaCantilever, large, FemMethod::kLarge)->Unit(benchmark::kMillisecond);
// The same on one thread (the serial code).
BENCHMARK_CAPTURE(BM_SofaCantilever, large_1thread, FemMethod::kLarge, false, 1)
    ->Unit(benchmark::kMillisecond);
// Same scene, CG with the Jacobi preconditioner (not SOFA's solver: converges further in the
// same 25-iteration cap).
BENCHMARK_CAPTURE(BM_SofaCantilever, large_jacobi, FemMethod::kLarge, true)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SofaCantilever, polar, FemMethod::kPolar)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SofaCantilever, svd, FemMethod::kSvd)->Unit(benchmark::kMillisecond);

// Kernels of one cantilever step.
void BM_CantileverKernel(benchmark::State& bench, int which) {
  SofaScene scene = MakeSofaCantilever(FemMethod::kLarge);
  SoftBody& body = *scene.body;
  BlockSparseMatrix a = body.MakeMatrix();
  Eigen::VectorXd x = body.fem().rest_positions() + 0.1 * Eigen::VectorXd::Random(body.num_dofs());
  Eigen::VectorXd f(x.size()), y(x.size());
  body.ComputeForce(x, f);
  body.AssembleStiffness(0.0011, TangentKind::kCorotational, a);
  body.FinishSystem(1.001, a);
  ConjugateGradient cg;
  for (auto _ : bench) {
    switch (which) {
      case 0:
        body.ComputeForce(x, f);
        break;
      case 1:
        body.AssembleStiffness(0.0011, TangentKind::kCorotational, a);
        break;
      case 2:
        a.Multiply(x, y);
        break;
      case 3: {
        y.setZero();
        cg.Solve(a, false, f, y, CgOptions{25, 1e-30, 1e-30});
        break;
      }
      case 4:
        body.FinishSystem(1.001, a);
        break;
      case 5:  // the step's element pass: forces, rotations and element blocks
        body.ComputeForceAndStiffness(x, f, 0.0011, a);
        break;
    }
  }
  bench.counters["blocks"] = a.num_blocks();
}
BENCHMARK_CAPTURE(BM_CantileverKernel, force_large, 0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CantileverKernel, assemble, 1)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CantileverKernel, spmv, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CantileverKernel, cg25, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CantileverKernel, finish_system, 4)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CantileverKernel, force_and_stiffness, 5)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace pliant::fem

BENCHMARK_MAIN();

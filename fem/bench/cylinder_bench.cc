// SOFA's cylinder.scn (9984 tets, implicit Euler, sparse direct solver), 200 steps per run:
// CHOLMOD refactorised every step (what SOFA's SparseLDL does) against the last factor used as
// CG preconditioner. And the quasi-static Newton solver on the same cylinder under a point load
// at its free end, over a sequence of load increments (as in a control loop).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "bench_util.h"
#include "pliant/fem/sofa_scenes.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

void BM_SofaCylinder(benchmark::State& bench, LinearSolverKind kind) {
  for (auto _ : bench) {
    bench.PauseTiming();
    SofaScene scene = MakeSofaCylinder(FemMethod::kLarge);
    scene.euler.linear_solver = kind;
    ImplicitEulerSolver solver(*scene.body, scene.euler);
    SoftBodyState state = scene.body->RestState();
    bench.ResumeTiming();
    const bench::EulerRun run = bench::RunEulerSteps(solver, state, 200);
    bench.PauseTiming();
    const double force = run.force, assembly = run.assembly, solve = run.solve, cpu = run.cpu;
    const long iterations = run.linear_iterations;
    const Vec3 tip = state.x.segment<3>(3 * scene.tracked_node);
    const double total = force + assembly + solve;
    bench.counters["ms_per_step_cpu"] = 1e3 * cpu / 200;
    bench.counters["ms_per_step"] = 1e3 * total / 200;
    bench.counters["steps_per_s"] = 200 / total;
    bench.counters["force_ms"] = 1e3 * force / 200;
    bench.counters["assembly_ms"] = 1e3 * assembly / 200;
    bench.counters["solve_ms"] = 1e3 * solve / 200;
    bench.counters["cg_iter_per_step"] = iterations / 200.0;
    bench.counters["refactorizations"] = solver.num_refactorizations();
    bench.counters["peak_rss_MB"] = bench::PeakRssMb();
    std::printf(
        "cylinder %s: node (0,5,40) ends at (%.8f %.8f %.8f) [SOFA 0.00214829 "
        "-17.0596473 38.3285298]\n",
        kind == LinearSolverKind::kCholmod ? "cholmod" : "factor-pcg", tip.x(), tip.y(), tip.z());
    bench.ResumeTiming();
  }
}
BENCHMARK_CAPTURE(BM_SofaCylinder, cholmod_every_step, LinearSolverKind::kCholmod)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_SofaCylinder, factor_pcg, LinearSolverKind::kFactorPcg)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

// Quasi-static: the cylinder clamped at z = 0, a lateral + axial point load at the free end
// ramped over 10 increments (each a Newton solve from the previous equilibrium).
void BM_CylinderNewton(benchmark::State& bench, LinearSolverKind kind) {
  for (auto _ : bench) {
    bench.PauseTiming();
    SofaScene scene = MakeSofaCylinder(FemMethod::kPolar);
    scene.body->SetGravity(Vec3::Zero(), false);
    StaticNewtonOptions options;
    options.linear_solver = kind;
    options.force_tolerance = 1e-8;
    options.displacement_tolerance = 1e-8;
    StaticNewtonSolver solver(*scene.body, options);
    SoftBodyState state = scene.body->RestState();
    int iterations = 0, refactorizations = 0, linear = 0, cuts = 0;
    double seconds = 0;
    bool all_converged = true;
    bench.ResumeTiming();
    const double cpu0 = bench::ProcessCpuSeconds();
    for (int inc = 1; inc <= 10; ++inc) {
      scene.body->SetPointForces({{scene.tracked_node, Vec3(0, -3.0 * inc, -1.0 * inc)}});
      const NewtonReport r = solver.Solve(state);
      iterations += r.iterations;
      refactorizations += r.refactorizations;
      linear += r.linear_iterations;
      cuts += r.line_search_cuts;
      seconds += r.seconds;
      all_converged &= r.status == NewtonStatus::kConverged;
    }
    const double cpu = bench::ProcessCpuSeconds() - cpu0;
    bench.PauseTiming();
    const Vec3 tip = state.x.segment<3>(3 * scene.tracked_node);
    // One-time: the symbolic analysis; and every numeric factorisation (here the first one,
    // with its first touch of the factor's memory); the rest is the steady per-iteration cost.
    const double analysis = solver.analysis_seconds(), factor = solver.factorization_seconds();
    bench.counters["analysis_ms"] = 1e3 * analysis;
    bench.counters["factorization_ms"] = 1e3 * factor;
    bench.counters["ms_per_newton_iter_steady"] = 1e3 * (seconds - analysis - factor) / iterations;
    bench.counters["ms_per_newton_iter"] = 1e3 * seconds / iterations;
    bench.counters["ms_per_newton_iter_cpu"] = 1e3 * cpu / iterations;
    bench.counters["newton_iters"] = iterations;
    bench.counters["refactorizations"] = refactorizations;
    bench.counters["cg_iters"] = linear;
    bench.counters["line_search_cuts"] = cuts;
    bench.counters["converged"] = all_converged;
    bench.counters["peak_rss_MB"] = bench::PeakRssMb();
    std::printf("newton %s: tip (%.10f %.10f %.10f)\n",
                kind == LinearSolverKind::kCholmod ? "cholmod" : "factor-pcg", tip.x(), tip.y(),
                tip.z());
    bench.ResumeTiming();
  }
}
BENCHMARK_CAPTURE(BM_CylinderNewton, cholmod, LinearSolverKind::kCholmod)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_CylinderNewton, factor_pcg, LinearSolverKind::kFactorPcg)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
}  // namespace pliant::fem

BENCHMARK_MAIN();

namespace pliant::fem {
namespace {

// Kernels of one Newton iteration on the 9984-tet cylinder, to see where the time goes.
struct CylinderKernels {
  SofaScene scene = MakeSofaCylinder(FemMethod::kPolar);
  BlockSparseMatrix k = scene.body->MakeMatrix();
  Eigen::VectorXd x, f, y;
  CylinderKernels() {
    x = scene.body->fem().rest_positions() + 0.05 * Eigen::VectorXd::Random(scene.body->num_dofs());
    f.resize(x.size());
    y.resize(x.size());
    scene.body->ComputeForce(x, f);
  }
};

void BM_Kernel(benchmark::State& bench, int which) {
  CylinderKernels c;
  CholmodSolver cholmod;
  c.scene.body->AssembleStiffness(1.0, TangentKind::kCorotational, c.k);
  c.scene.body->FinishSystem(0.0, c.k);
  cholmod.Factorize(c.k);
  for (auto _ : bench) {
    switch (which) {
      case 0:
        c.scene.body->ComputeForce(c.x, c.f);
        break;
      case 1:
        c.scene.body->AssembleStiffness(1.0, TangentKind::kCorotational, c.k);
        break;
      case 2:
        c.scene.body->AssembleStiffness(1.0, TangentKind::kExact, c.k);
        break;
      case 3:
        c.k.Multiply(c.x, c.y);
        break;
      case 4:
        cholmod.Solve(c.f, c.y);
        break;
      case 5:
        cholmod.Factorize(c.k);
        break;
    }
  }
  bench.counters["nnz_L"] = cholmod.factor_nonzeros();
}
BENCHMARK_CAPTURE(BM_Kernel, force_polar, 0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Kernel, assemble_corotational, 1)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Kernel, assemble_exact, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Kernel, spmv, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Kernel, cholmod_solve, 4)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Kernel, cholmod_factorize, 5)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace pliant::fem

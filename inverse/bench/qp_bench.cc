// The dense QP on problems shaped like the inverse problem of [Ficuciello et al., Sec. III]:
//   min 1/2 |W_ea l + d_e|^2 + eps/2 l^T W_aa l,  0 <= l <= maxForce,
//   minDisp <= W_aa l + d_a <= maxDisp            (one stroke row per actuator)
// with n = 3..5 actuators and 3 or 5 effector rows. "cold": every solve from scratch; "warm":
// the effector targets (d_e) and the free strokes (d_a) drift a little between solves, as in
// the 600 Hz control loop, and each solve starts from the previous working set.
// Counters: us_per_solve (mean wall time of Solve, from QpResult::seconds), us_p50, us_p99 and
// us_max (its median, 99th percentile and maximum: on a loaded machine the median is the
// solver, the mean and the tail include preemption), iterations (working-set changes per solve), at_bound
// (active constraints at the optimum, per solve), not_optimal (solves neither optimal nor
// relaxed: must be 0). The Time column adds Google Benchmark's pause/resume overhead.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <algorithm>
#include <random>
#include <vector>

#include "pliant/inverse/qp.h"

namespace pliant::inverse {
namespace {

struct InverseProblems {
  Eigen::MatrixXd Wea, Waa;
  Eigen::VectorXd de, da;
  QpProblem qp;
};

InverseProblems Make(int n, int ne, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0, 1);
  InverseProblems p;
  p.Wea.resize(ne, n);
  Eigen::MatrixXd G(n, n);
  for (int i = 0; i < ne; ++i)
    for (int j = 0; j < n; ++j) p.Wea(i, j) = N(rng);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) G(i, j) = N(rng);
  p.Waa = G * G.transpose() / n + 0.2 * Eigen::MatrixXd::Identity(n, n);
  p.de = Eigen::VectorXd::NullaryExpr(ne, [&] { return 1.5 * N(rng); });
  p.da = Eigen::VectorXd::NullaryExpr(n, [&] { return 0.1 * N(rng); });
  const double eps = 1e-3;
  p.qp.hessian = p.Wea.transpose() * p.Wea + eps * p.Waa;
  p.qp.lower = Eigen::VectorXd::Zero(n);
  p.qp.upper = Eigen::VectorXd::Constant(n, 2.0);
  p.qp.rows = p.Waa;
  return p;
}

void Update(InverseProblems& p) {
  const int n = static_cast<int>(p.Waa.rows());
  p.qp.gradient = p.Wea.transpose() * p.de;
  p.qp.row_lower = Eigen::VectorXd::Constant(n, -0.8) - p.da;
  p.qp.row_upper = Eigen::VectorXd::Constant(n, 0.8) - p.da;
}

void BM_Qp(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int ne = static_cast<int>(state.range(1));
  const bool warm = state.range(2) != 0;
  // 64 independent problems, cycled (cold), or one drifting problem per 64 (warm).
  std::vector<InverseProblems> problems;
  for (unsigned s = 0; s < 64; ++s) {
    problems.push_back(Make(n, ne, 1000 * n + 10 * ne + s));
    Update(problems.back());
  }
  std::mt19937 rng(1);
  std::normal_distribution<double> N(0, 1);
  QpSolver solver;
  QpResult result;
  QpOptions options;
  options.warm_start = warm;
  long solves = 0, iterations = 0, active = 0, not_optimal = 0;
  double seconds = 0;
  std::vector<double> times;
  times.reserve(1 << 20);
  size_t which = 0;
  for (auto _ : state) {
    state.PauseTiming();
    InverseProblems& p = problems[warm ? (solves / 256) % problems.size() : which];
    if (warm) {
      if (solves % 256 == 0) solver.ResetWarmStart();
      for (int i = 0; i < ne; ++i) p.de[i] += 0.01 * N(rng);  // the target moves a little
      for (int i = 0; i < n; ++i) p.da[i] += 0.002 * N(rng);
      Update(p);
    }
    which = (which + 1) % problems.size();
    state.ResumeTiming();
    solver.Solve(p.qp, options, &result);
    benchmark::DoNotOptimize(result.x.data());
    seconds += result.seconds;
    if (times.size() < times.capacity()) times.push_back(result.seconds);
    ++solves;
    iterations += result.iterations;
    not_optimal += result.status != QpStatus::kOptimal &&
                   result.status != QpStatus::kInfeasibleRelaxed;
    for (QpActive a : result.bound_active) active += a != QpActive::kInactive;
    for (QpActive a : result.row_active) active += a != QpActive::kInactive;
  }
  state.counters["us_per_solve"] = 1e6 * seconds / static_cast<double>(solves);
  std::sort(times.begin(), times.end());
  if (!times.empty()) {
    state.counters["us_p50"] = 1e6 * times[times.size() / 2];
    state.counters["us_p99"] = 1e6 * times[times.size() * 99 / 100];
    state.counters["us_max"] = 1e6 * times.back();
  }
  state.counters["iterations"] = static_cast<double>(iterations) / static_cast<double>(solves);
  state.counters["at_bound"] = static_cast<double>(active) / static_cast<double>(solves);
  state.counters["not_optimal"] = static_cast<double>(not_optimal);
}

void Args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n", "effectors", "warm"});
  for (int warm : {0, 1}) {
    for (int n : {3, 4, 5}) {
      for (int ne : {3, 5}) b->Args({n, ne, warm});
    }
  }
}
BENCHMARK(BM_Qp)->Apply(Args)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace pliant::inverse

BENCHMARK_MAIN();

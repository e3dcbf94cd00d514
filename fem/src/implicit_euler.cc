#include "pliant/fem/implicit_euler.h"

#include <chrono>

#include "pliant/core/error.h"

namespace pliant::fem {
namespace {
using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}
}  // namespace

ImplicitEulerSolver::ImplicitEulerSolver(SoftBody& body, const ImplicitEulerOptions& options)
    : body_(body), options_(options), factor_pcg_(options.factor_pcg) {
  PLIANT_CHECK_INPUT(options.dt > 0, core::SourceLocation{},
                     "EulerImplicitSolver: dt = ", options.dt, " must be positive");
  PLIANT_CHECK_INPUT(options.rayleigh_mass >= 0 && options.rayleigh_stiffness >= 0,
                     core::SourceLocation{},
                     "EulerImplicitSolver: rayleighMass = ", options.rayleigh_mass,
                     " and rayleighStiffness = ", options.rayleigh_stiffness, " must be >= 0");
  a_ = body.MakeMatrix();
  // Threads for the CG path only: beside CHOLMOD's own BLAS threads a second pool
  // oversubscribes the cores (seen: a 1500-step CHOLMOD test 500x slower).
  if (options.linear_solver == LinearSolverKind::kCg) {
    auto pool = std::make_unique<ThreadPool>(options.num_threads);
    if (pool->size() > 1) {
      pool_ = std::move(pool);
      a_.PlanThreads(pool_->size());
    }
  }
  const int n = body.num_dofs();
  f_.resize(n);
  b_.resize(n);
  dv_.resize(n);
  kv_.resize(n);
}

int ImplicitEulerSolver::num_refactorizations() const {
  switch (options_.linear_solver) {
    case LinearSolverKind::kCholmod:
      return cholmod_.num_factorizations();
    case LinearSolverKind::kFactorPcg:
      return factor_pcg_.num_refactorizations();
    default:
      return 0;
  }
}

StepReport ImplicitEulerSolver::Step(SoftBodyState& state) {
  StepReport report;
  const double h = options_.dt, am = options_.rayleigh_mass, ak = options_.rayleigh_stiffness;
  const auto t0 = Clock::now();
  // a = h (h + ak) K (with the forces, in one element pass); kv = a v = h (h + ak) K v.
  body_.ComputeForceAndStiffness(state.x, f_, h * (h + ak), a_, pool_.get(), h * h);
  const auto t1 = Clock::now();
  a_.Multiply(state.v, kv_, pool_.get());
  b_ = h * f_ - kv_ - (h * am) * body_.mass().cwiseProduct(state.v);
  // The interactions' own damping (on velocities relative to the shapes): h f_d(v + dv) ~
  // h f_d(v) - h C dv.
  fd_.setZero(b_.size());
  body_.AddInteractionDamping(state.v, fd_, h, a_);
  b_ += h * fd_;
  body_.ProjectFixed(b_);
  body_.FinishSystem(1 + h * am, a_);
  const auto t2 = Clock::now();
  dv_.setZero();
  switch (options_.linear_solver) {
    case LinearSolverKind::kCg: {
      const CgResult r = cg_.Solve(a_, options_.jacobi, b_, dv_, options_.cg, pool_.get());
      report.linear_iterations = r.iterations;
      report.linear_converged = r.converged;
      break;
    }
    case LinearSolverKind::kCholmod:
      report.refactorized = true;
      if (cholmod_.Factorize(a_)) {
        cholmod_.Solve(b_, dv_);
      } else {
        report.linear_converged = false;
        dv_.setZero();
      }
      break;
    case LinearSolverKind::kFactorPcg: {
      const FactorPcgResult r = factor_pcg_.Solve(a_, b_, dv_);
      report.linear_iterations = r.iterations;
      report.refactorized = r.refactorized;
      report.linear_converged = r.ok;
      if (!r.ok) dv_.setZero();
      break;
    }
  }
  body_.ProjectFixed(dv_);
  state.v += dv_;
  state.x += h * state.v;
  state.time += h;
  const auto t3 = Clock::now();
  report.inverted_elements = body_.fem_data().num_inverted;
  report.force_seconds = Seconds(t0, t1);
  report.assembly_seconds = Seconds(t1, t2);
  report.solve_seconds = Seconds(t2, t3);
  return report;
}

}  // namespace pliant::fem

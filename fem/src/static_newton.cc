#include "pliant/fem/static_newton.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "pliant/core/error.h"

namespace pliant::fem {

std::string_view NewtonStatusName(NewtonStatus status) {
  switch (status) {
    case NewtonStatus::kConverged:
      return "converged";
    case NewtonStatus::kMaxIterations:
      return "max_iterations";
    case NewtonStatus::kLinearSolverFailed:
      return "linear_solver_failed";
    case NewtonStatus::kDiverged:
      return "diverged";
  }
  return "?";
}

StaticNewtonSolver::StaticNewtonSolver(SoftBody& body, const StaticNewtonOptions& options)
    : body_(&body),
      options_(options),
      factor_pcg_(std::make_unique<FactorPcgSolver>(options.factor_pcg)) {
  PLIANT_CHECK_INPUT(options.max_iterations > 0 && options.force_tolerance > 0 &&
                         options.displacement_tolerance > 0,
                     core::SourceLocation{},
                     "StaticSolver: maxIterations, forceTolerance and displacementTolerance must "
                     "be positive");
  Size();
}

void StaticNewtonSolver::Size() {
  const Eigen::VectorXd& rest = body_->fem().rest_positions();
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
  for (int i = 0; i < body_->num_nodes(); ++i) {
    lo = lo.cwiseMin(rest.segment<3>(3 * i));
    hi = hi.cwiseMax(rest.segment<3>(3 * i));
  }
  length_ = (hi - lo).norm();
  k_ = body_->MakeMatrix();
  const int n = body_->num_dofs();
  f_.resize(n);
  dx_.resize(n);
  x_trial_.resize(n);
  f_trial_.resize(n);
}

void StaticNewtonSolver::Rebind(SoftBody& body) {
  const BlockSparseMatrix pattern = body.MakeMatrix();
  const bool same_pattern =
      pattern.row_start() == k_.row_start() && pattern.block_col() == k_.block_col();
  body_ = &body;
  Size();
  if (same_pattern) return;
  if (cholmod_.analyzed()) cholmod_.Analyze(k_);
  factor_pcg_ = std::make_unique<FactorPcgSolver>(options_.factor_pcg);
}

int StaticNewtonSolver::num_analyses() const {
  return cholmod_.num_analyses() + factor_pcg_->cholmod().num_analyses();
}

double StaticNewtonSolver::analysis_seconds() const {
  return cholmod_.analysis_seconds() + factor_pcg_->cholmod().analysis_seconds();
}

double StaticNewtonSolver::factorization_seconds() const {
  return cholmod_.factorization_seconds() + factor_pcg_->cholmod().factorization_seconds();
}

int StaticNewtonSolver::num_factorizations() const {
  return cholmod_.num_factorizations() + factor_pcg_->num_refactorizations();
}

bool StaticNewtonSolver::SolveLinear(double eta, NewtonReport& report) {
  // Assembles K at the last ComputeForce (the current iterate) and solves K dx = f.
  for (int attempt = 0; attempt < 2; ++attempt) {
    const TangentKind kind = attempt == 0 ? options_.tangent : TangentKind::kCorotational;
    body_->AssembleStiffness(1.0, kind, k_);
    body_->FinishSystem(0.0, k_);
    dx_.setZero();
    bool ok = false;
    switch (options_.linear_solver) {
      case LinearSolverKind::kCholmod:
        ok = cholmod_.Factorize(k_);
        ++report.refactorizations;
        if (ok) cholmod_.Solve(f_, dx_);
        break;
      case LinearSolverKind::kFactorPcg: {
        factor_pcg_->set_tolerance(eta);
        const FactorPcgResult r = factor_pcg_->Solve(k_, f_, dx_);
        ok = r.ok;
        report.linear_iterations += r.iterations;
        report.refactorizations += r.refactorized;
        break;
      }
      case LinearSolverKind::kCg: {
        CgOptions cg = options_.cg;
        cg.tolerance = eta;
        const CgResult r = cg_.Solve(k_, /*jacobi=*/true, f_, dx_, cg);
        ok = r.converged;
        report.linear_iterations += r.iterations;
        break;
      }
    }
    if (ok && dx_.allFinite()) return true;
    if (kind == TangentKind::kCorotational) return false;
    ++report.tangent_fallbacks;
  }
  return false;
}

NewtonReport StaticNewtonSolver::Solve(SoftBodyState& state) {
  const auto start = std::chrono::steady_clock::now();
  NewtonReport report;
  // Reference force: the external load (gravity + point loads) or, if larger (prescribed
  // displacements, a start away from equilibrium), the initial residual.
  double load = 0;
  {
    const Eigen::VectorXd f_ext = body_->ExternalLoad();
    load = f_ext.norm();
  }
  body_->ComputeForce(state.x, f_);
  double norm_f = f_.norm();
  double energy = body_->potential_energy();
  load = std::max(load, norm_f);
  if (!(load > 0)) load = 1;
  const bool use_energy = body_->conservative();
  double last_increment = -1;  // of the previous iteration, none yet
  for (int it = 0; it < options_.max_iterations; ++it) {
    report.iterations = it + 1;
    if (!std::isfinite(norm_f)) {
      report.status = NewtonStatus::kDiverged;
      break;
    }
    const double eta = std::clamp(norm_f / load, options_.linear_tolerance_min, 1e-2);
    if (!SolveLinear(eta, report)) {
      report.status = NewtonStatus::kLinearSolverFailed;
      break;
    }
    if (it == 0) {
      // With no load and a start at equilibrium, the residual is round-off and a reference
      // made of it is never beaten: the reference is at least the force that displaces the
      // body by 1e-5 of its size, k_max L 1e-5 (k_max the largest diagonal of K), so that an
      // unloaded body converges at once and a loaded one is unaffected.
      double k_max = 0;
      for (int i = 0; i < k_.num_block_rows(); ++i) {
        const double* b = k_.block(k_.BlockIndex(i, i));
        k_max = std::max({k_max, b[0], b[4], b[8]});
      }
      load = std::max(load, 1e-5 * k_max * length_);
    }
    double alpha = 1;
    const double slope = f_.dot(dx_);  // -dPi/dalpha at alpha = 0
    const double energy0 = energy;
    for (int ls = 0;; ++ls) {
      x_trial_ = state.x + alpha * dx_;
      body_->ComputeForce(x_trial_, f_trial_);
      const double norm_trial = f_trial_.norm();
      bool accept = !options_.line_search || !(slope > 0);
      if (!accept && use_energy) {
        accept = body_->potential_energy() <= energy0 - 1e-4 * alpha * slope;
        // A predicted decrease below the round-off of the energy sum (near convergence) makes
        // the Armijo test noise, which cut good steps down to the full-step fallback (10
        // force passes): there the step is judged by |f| instead.
        if (!accept && alpha * slope <= 1e-11 * std::abs(energy0)) accept = norm_trial < norm_f;
      } else if (!accept) {
        accept = norm_trial <= (1 - 1e-4 * alpha) * norm_f;
      }
      if (!accept && ls >= options_.max_line_search) {
        // No sufficient decrease: the full Newton step is the better bet (as without search).
        alpha = 1;
        x_trial_ = state.x + dx_;
        body_->ComputeForce(x_trial_, f_trial_);
        accept = true;
      }
      if (accept) {
        norm_f = f_trial_.norm();
        energy = body_->potential_energy();
        break;
      }
      alpha *= 0.5;
      ++report.line_search_cuts;
    }
    state.x = x_trial_;
    std::swap(f_, f_trial_);
    report.increment = alpha * dx_.lpNorm<Eigen::Infinity>() / length_;
    report.residual = norm_f / load;
    // A full step at least halving the previous one: the next is estimated at this rate.
    const bool estimate = options_.estimate_next_increment && alpha == 1 &&
                          last_increment > 0 && report.increment <= 0.5 * last_increment;
    const double increment =
        estimate ? report.increment * (report.increment / last_increment) : report.increment;
    last_increment = report.increment;
    if (report.residual <= options_.force_tolerance &&
        increment <= options_.displacement_tolerance) {
      report.status = NewtonStatus::kConverged;
      break;
    }
    if (it + 1 == options_.max_iterations) report.status = NewtonStatus::kMaxIterations;
  }
  report.residual = norm_f / load;
  report.inverted_elements = body_->fem_data().num_inverted;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace pliant::fem

// Quasi-static equilibrium f(x) = 0 (elastic + gravity + point loads + contact, fixed nodes
// held) by Newton-Raphson [Wriggers, Nonlinear FEM, ch. 5]:
//   K(x_k) dx = f(x_k),  x_{k+1} = x_k + alpha dx,  K = -df/dx (exact tangent by default),
// with a backtracking line search (alpha = 1, 1/2, ...): for conservative methods (small,
// polar, svd) on the total potential energy Pi (Armijo: Pi(x + alpha dx) <= Pi(x) -
// 1e-4 alpha f.dx), which accepts the good steps of a rotating beam that transiently raise
// |f|; for `large` (no energy) on |f|, taking the full step when no cut reduces |f|. Converged when
// |f| <= force_tolerance * F_ref, F_ref = max(|f_ext|, |f(x_0)|) (the load, or the initial residual
// when displacements drive the problem), and |dx|_inf <= displacement_tolerance * L (L = rest
// bounding-box diagonal). If the exact tangent is not positive definite, the iteration falls back
// to the corotational one. Iterative linear solves are inexact Newton [Eisenstat & Walker 1996]: CG
// stops at |r| <= eta |f|, eta = clamp(|f| / F_ref, linear_tolerance_min, 1e-2), which keeps
// quadratic convergence near the solution and wastes no CG iterations far from it. Solve never
// throws; the status says how it ended.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string_view>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/implicit_euler.h"
#include "pliant/fem/linear_solvers.h"
#include "pliant/fem/soft_body.h"

namespace pliant::fem {

enum class NewtonStatus { kConverged, kMaxIterations, kLinearSolverFailed, kDiverged };
std::string_view NewtonStatusName(NewtonStatus status);

struct StaticNewtonOptions {
  int max_iterations = 30;
  double force_tolerance = 1e-8;         ///< relative to F_ref = max(|f_ext|, |f(x_0)|)
  double displacement_tolerance = 1e-8;  ///< relative to the rest bounding-box diagonal
  bool line_search = true;
  int max_line_search = 10;
  TangentKind tangent = TangentKind::kExact;
  LinearSolverKind linear_solver = LinearSolverKind::kCholmod;
  CgOptions cg{2000, 1e-10, 1e-300};  ///< for kCg (Jacobi-preconditioned)
  FactorPcgOptions factor_pcg{1e-10, 100, 12};
  double linear_tolerance_min = 1e-12;  ///< floor of eta for kCg / kFactorPcg
  /// The increment test on the next step instead of the last one, estimated at the last
  /// step's rate: |dx_k| |dx_k| / |dx_{k-1}| (a linear rate; Newton's is quadratic, so the
  /// real next step is smaller). Saves the iteration that only confirms convergence.
  bool estimate_next_increment = false;
};

struct NewtonReport {
  NewtonStatus status = NewtonStatus::kMaxIterations;
  int iterations = 0;
  double residual = 0;   ///< |f| / F_ref at exit
  double increment = 0;  ///< |dx|_inf / L of the last iteration
  int linear_iterations = 0;
  int refactorizations = 0;
  int line_search_cuts = 0;
  int tangent_fallbacks = 0;  ///< iterations that used the corotational tangent instead
  int inverted_elements = 0;
  double seconds = 0;
};

class StaticNewtonSolver {
 public:
  StaticNewtonSolver(SoftBody& body, const StaticNewtonOptions& options);
  /// Iterates from state.x to equilibrium; state.v is left untouched.
  NewtonReport Solve(SoftBodyState& state);
  /// Solves for `body` from now on (a body rebuilt after a parameter changed). If its matrix
  /// pattern is the one analysed, the CHOLMOD symbolic analysis and the last factor are kept
  /// (the factor then preconditions kFactorPcg), else both are redone at the next solve.
  void Rebind(SoftBody& body);

  int num_analyses() const;        ///< CHOLMOD symbolic analyses so far
  int num_factorizations() const;  ///< CHOLMOD numeric factorisations so far
  double analysis_seconds() const;       ///< wall time in CHOLMOD analyses so far (s)
  double factorization_seconds() const;  ///< wall time in CHOLMOD factorisations so far (s)

 private:
  bool SolveLinear(double eta, NewtonReport& report);
  void Size();
  SoftBody* body_;
  StaticNewtonOptions options_;
  double length_ = 1;
  BlockSparseMatrix k_;
  Eigen::VectorXd f_, dx_, x_trial_, f_trial_;
  ConjugateGradient cg_;
  CholmodSolver cholmod_;
  std::unique_ptr<FactorPcgSolver> factor_pcg_;  // replaced when the pattern changes
};

}  // namespace pliant::fem

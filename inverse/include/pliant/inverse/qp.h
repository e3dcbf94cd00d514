// A dense convex quadratic program with bounds and two-sided linear rows, solved by a primal
// active-set method [Nocedal & Wright, Numerical Optimization, 2nd ed., sec. 16.5, alg. 16.3]
// with warm start from the previous working set. No QP solver is packaged in Debian 12, hence
// this one. Used for the fingertip forces of [Ficuciello et al., FEM-based Deformation Control
// for Dexterous Manipulation of 3D Soft Objects, Sec. III] at 600 Hz and more.
//
//   minimise    1/2 x^T H x + g^T x                   H: n x n symmetric positive SEMI-definite
//   subject to  lower <= x <= upper                    (entries may be -inf / +inf)
//               row_lower <= A x <= row_upper          A: m x n (entries may be -inf / +inf)
//
// KKT conditions, in the sign convention of the multipliers returned:
//   H x + g - A^T mu_r - mu_b = 0,   mu >= 0 where a constraint sits at its lower value,
//   mu <= 0 at its upper value, mu = 0 where inactive, any sign where lower == upper.
//
// Method. The working set W (bounds and rows held at one of their values) is kept linearly
// independent; A_W^T = Q1 R and Z (Q = [Q1 Z], Householder, updated by one reflector per added
// constraint) give the null space. On it the reduced Hessian Z^T H Z is diagonalised (Jacobi):
// curvature <= 1e-11 n max|H| counts as zero. If the reduced gradient has a component along
// zero curvature (> tolerance) the step is that descent direction, along which the objective is
// linear: a constraint blocks it, or kUnbounded. Otherwise the step is the minimum-norm Newton
// step on the positive-curvature part (so a singular H never divides by ~0). A constraint is
// added only if its normal has a component > 1e-11 |c| outside span(W) (a duplicated row, a
// row equal to a bound, a zero row are never added: they stay satisfied); on a stationary point
// the multipliers A_W^T mu = grad decide: all signs right -> optimal, else the most violating
// is dropped (Bland's smallest index after 2 (n + m) + 10 changes, against cycling).
//
// Always returns a point:
//  - H singular (rank-deficient W in the inverse problem): the optimum is not unique; the
//    solver returns one optimum (minimum-norm steps on the null space of the working set), and
//    the status stays kOptimal.
//  - the objective unbounded below on the feasible set: kUnbounded with the last iterate. A
//    curvature below the rank threshold above counts as zero (a minimiser at ~1e11 |g|/|H|
//    is reported unbounded).
//  - infeasible constraints (a stroke window that no force within bounds reaches, a zero row
//    whose window excludes 0, or row_lower > row_upper): the "elastic" solution. Bounds on x
//    are kept hard; the rows are softened: phase 1 minimises the total violation
//    sum_i max(0, row_lower_i - a_i x)^2 + max(0, a_i x - row_upper_i)^2 over the box, as the
//    bound-constrained QP min 1/2 |A x - y|^2 in (x, y) with y in the row windows; then the
//    objective is minimised among the minimisers (the residual A x - y is unique, so a violated
//    row becomes an equality at its phase-1 value). Status kInfeasibleRelaxed, max_violation
//    > 0. KktResidual checks such rows as equalities at their value.
// Tolerances are relative, so units do not matter (N and m/N, or mm): a constraint value v
// meets its bound b to `tolerance` max(|v|, |b|, |c| |x|_inf) (only the bound at hand counts:
// a finite 1e30 standing for "no limit" loosens nothing); multiplier signs and reduced
// gradients to 100 `tolerance` max(|g|, |H x|), floored at the rounding 64 eps n max|H| |x|.
// Never throws for a numerical reason; a malformed problem (sizes that do not match, NaN or inf
// in H, g or A, NaN in a bound, lower > upper on a bound, lower = +inf, upper = -inf, an
// indefinite H met on the way) gives kInvalidProblem and x = 0 with a message in `detail`.
// Solve allocates only when n or m grows beyond what it saw before (with the overload that
// fills a QpResult in place; the one returning a QpResult allocates its vectors).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace pliant::inverse {

struct QpProblem {
  Eigen::MatrixXd hessian;    ///< n x n, symmetric PSD (only the lower triangle need be exact)
  Eigen::VectorXd gradient;   ///< n
  Eigen::VectorXd lower;      ///< n (may be -inf)
  Eigen::VectorXd upper;      ///< n (may be +inf)
  Eigen::MatrixXd rows;       ///< m x n (m may be 0)
  Eigen::VectorXd row_lower;  ///< m (may be -inf)
  Eigen::VectorXd row_upper;  ///< m (may be +inf)
};

enum class QpStatus {
  kOptimal,            ///< KKT satisfied to tolerance
  kInfeasibleRelaxed,  ///< rows could not all hold: least violation, then optimum (see above)
  kUnbounded,          ///< objective unbounded below on the feasible set
  kMaxIterations,      ///< iteration cap reached; x feasible (the bounds only, if the cap
                       ///< came in phase 1), not proven optimal
  kInvalidProblem,     ///< malformed input (see detail)
};
std::string_view QpStatusName(QpStatus status);  ///< "optimal", "infeasible_relaxed", ...

struct QpOptions {
  int max_iterations = 200;       ///< working-set changes (both phases together)
  double tolerance = 1e-12;       ///< relative feasibility / optimality tolerance
  /// Start from the previous solve's working set if n and m match: its equality-constrained
  /// minimiser, when feasible, is the start point (0 iterations if it is still optimal);
  /// otherwise the previous working set is tried first among the constraints active after
  /// phase 1.
  bool warm_start = true;
};

/// Where a constraint sits in the final working set (an equality, lower == upper, shows the
/// side its multiplier's sign points to). A constraint active at x but dependent on the
/// working set (a duplicated row) shows kInactive with multiplier 0.
enum class QpActive : signed char { kInactive = 0, kLower = -1, kUpper = 1 };

struct QpResult {
  QpStatus status = QpStatus::kInvalidProblem;
  Eigen::VectorXd x;                ///< n
  /// n, KKT multipliers of the bounds (>= 0 at lower, <= 0 at upper); all 0 unless the status
  /// is kOptimal or kInfeasibleRelaxed.
  Eigen::VectorXd bound_multipliers;
  Eigen::VectorXd row_multipliers;    ///< m, same sign convention for the rows
  std::vector<QpActive> bound_active;  ///< n
  std::vector<QpActive> row_active;    ///< m
  double objective = 0;        ///< 1/2 x^T H x + g^T x
  double max_violation = 0;    ///< largest row violation at x (within tolerance of 0 unless
                               ///< kInfeasibleRelaxed)
  int iterations = 0;          ///< working-set changes (adds + drops), both phases
  bool warm_started = false;   ///< started from the previous working set's minimiser
  double seconds = 0;          ///< wall time of Solve
  std::string detail;          ///< why, for kInvalidProblem / kMaxIterations
};

class QpSolver {
 public:
  QpSolver();
  ~QpSolver();
  QpSolver(const QpSolver& other);  ///< copies the warm-start state
  QpSolver& operator=(const QpSolver& other);
  QpSolver(QpSolver&&) noexcept;
  QpSolver& operator=(QpSolver&&) noexcept;

  QpResult Solve(const QpProblem& problem, const QpOptions& options = {});
  /// Same, into `result`, reusing its storage: with this overload a steady-state solve (sizes
  /// not growing) performs no heap allocation at all.
  void Solve(const QpProblem& problem, const QpOptions& options, QpResult* result);
  /// Forgets the working set, so the next Solve starts cold.
  void ResetWarmStart();

  struct Workspace;  ///< internal (qp.cc)

 private:
  std::unique_ptr<Workspace> ws_;
};

/// The KKT residual of a result, scaled, the largest of: stationarity |H x + g - A^T mu_r -
/// mu_b|_inf, less its rounding 64 eps n |(|H| |x| + |A|^T |mu_r| + |g|)|_inf, over
/// max(|g|, |H x|, |A^T mu_r|, |mu_b|); violation of a bound b by v, over
/// max(|v|, |b|, |c| |x|_inf); complementarity min(|mu| |c| / that dual scale, slack / that
/// primal scale); a multiplier on an infinite side (wrong dual sign). Rows of a
/// kInfeasibleRelaxed result that are violated count as equalities at their value. For tests
/// and for reporting; infinity if the sizes of result and problem do not match.
double KktResidual(const QpProblem& problem, const QpResult& result);

}  // namespace pliant::inverse

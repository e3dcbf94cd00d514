// A dense convex quadratic program with bounds and two-sided linear rows, solved by a primal
// active-set method [Nocedal & Wright, Numerical Optimization, 2nd ed., sec. 16.5] with warm
// start from the previous working set. No QP solver is packaged in Debian 12, hence this one.
//
//   minimise    1/2 x^T H x + g^T x                   H: n x n symmetric positive SEMI-definite
//   subject to  lower <= x <= upper                    (entries may be -inf / +inf)
//               row_lower <= A x <= row_upper          A: m x n (entries may be -inf / +inf)
//
// Always returns a point:
//  - H singular (rank-deficient W in the inverse problem): the optimum is not unique; the
//    solver returns one optimum (minimum-norm step on the null space of the working set), and
//    the status stays kOptimal.
//  - the objective unbounded below on the feasible set: kUnbounded with the last iterate.
//  - infeasible constraints (a stroke window that no force within bounds reaches, or
//    lower > upper after tolerances): the "elastic" solution. Bounds on x are kept hard; the
//    rows are softened: first the total violation sum_i max(0, violation_i)^2 is minimised, then
//    the objective among the minimisers. Status kInfeasibleRelaxed, max_violation > 0.
// Never throws for a numerical reason; a malformed problem (sizes that do not match, NaN,
// lower > upper on a bound) gives kInvalidProblem and x = 0 with a message in `detail`.
// Solve allocates only when n or m grows beyond what it saw before.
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
  kMaxIterations,      ///< iteration cap reached; x feasible, not proven optimal
  kInvalidProblem,     ///< malformed input (see detail)
};
std::string_view QpStatusName(QpStatus status);  ///< "optimal", "infeasible_relaxed", ...

struct QpOptions {
  int max_iterations = 200;       ///< working-set changes
  double tolerance = 1e-12;       ///< relative feasibility / optimality tolerance
  bool warm_start = true;         ///< start from the previous solve's working set if sizes match
};

/// Where a constraint sits in the final working set.
enum class QpActive : signed char { kInactive = 0, kLower = -1, kUpper = 1 };

struct QpResult {
  QpStatus status = QpStatus::kInvalidProblem;
  Eigen::VectorXd x;                ///< n
  Eigen::VectorXd bound_multipliers;  ///< n, KKT multipliers of the bounds (>= 0 at lower, <= 0 at upper)
  Eigen::VectorXd row_multipliers;    ///< m, same sign convention for the rows
  std::vector<QpActive> bound_active;  ///< n
  std::vector<QpActive> row_active;    ///< m
  double objective = 0;        ///< 1/2 x^T H x + g^T x
  double max_violation = 0;    ///< largest row violation (0 unless kInfeasibleRelaxed)
  int iterations = 0;
  bool warm_started = false;
  double seconds = 0;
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

/// The KKT residual of a result (stationarity, primal feasibility, complementarity, dual signs),
/// the largest absolute violation: for tests and for reporting.
double KktResidual(const QpProblem& problem, const QpResult& result);

}  // namespace pliant::inverse

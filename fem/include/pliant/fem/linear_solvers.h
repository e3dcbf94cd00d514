// Linear solvers for the symmetric positive definite systems of the FEM steps.
//
//  - ConjugateGradient: [Hestenes & Stiefel 1952], matrix-free (any y = A x operator) or on a
//    BlockSparseMatrix, optionally preconditioned (Jacobi, or any z = M^-1 r). Stops when
//    |r| <= tolerance |b|, when p^T A p < threshold, or after max_iterations. SOFA's
//    CGLinearSolver tests |r|^2 / |b|^2 <= tolerance: its tolerance 1e-9 is sqrt(1e-9) here.
//  - CholmodSolver: sparse Cholesky from SuiteSparse CHOLMOD [Chen et al. 2008], supernodal
//    (BLAS-3, OpenBLAS here). The symbolic analysis (fill-reducing ordering, elimination tree,
//    supernodes) is done once per pattern; each Factorize only refreshes the values.
//  - FactorPcgSolver: CG preconditioned by the last CHOLMOD factor of a slowly changing matrix;
//    refactorises when the iteration count reaches `refactor_iterations` (or CG fails), so most
//    steps cost a few triangular solves instead of a factorisation.
// All solves run without allocation once the sizes are set.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <vector>

#include "pliant/fem/block_sparse_matrix.h"

namespace pliant::fem {

struct CgOptions {
  int max_iterations = 25;
  double tolerance = 1e-10;  ///< on |r| / |b|
  double threshold = 1e-30;  ///< smallest accepted p^T A p (breakdown guard)
};

struct CgResult {
  int iterations = 0;
  double relative_residual = 0;  ///< |r| / |b| at exit (recurrence residual)
  bool converged = false;
};

class ConjugateGradient {
 public:
  using Operator = std::function<void(const Eigen::VectorXd& in, Eigen::VectorXd& out)>;

  /// Solves A x = b from the initial guess in x. `preconditioner` may be empty (plain CG).
  CgResult Solve(const Operator& a, const Operator& preconditioner, const Eigen::VectorXd& b,
                 Eigen::VectorXd& x, const CgOptions& options);
  /// On an assembled matrix, optionally with the Jacobi preconditioner diag(A)^-1; the
  /// products on `pool`'s threads when given (a.PlanThreads(pool->size()) done).
  CgResult Solve(const BlockSparseMatrix& a, bool jacobi, const Eigen::VectorXd& b,
                 Eigen::VectorXd& x, const CgOptions& options, ThreadPool* pool = nullptr);

 private:
  // Sizes the work vectors (z_ when `with_z`) and sets r_ = b - A x, A x by `multiply(x, q_)`
  // (r_ = b from x = 0, SOFA's default start: one product saved). Returns false for b = 0: x
  // is then 0 and `result` converged. Otherwise *norm_b = |b|.
  template <class Multiply>
  bool Start(const Multiply& multiply, bool with_z, const Eigen::VectorXd& b, Eigen::VectorXd& x,
             CgResult& result, double* norm_b);
  template <class Direction>
  CgResult Run(Direction&& direction, const Operator& a, const Operator& preconditioner,
               const Eigen::VectorXd& b, Eigen::VectorXd& x, const CgOptions& options);
  // Solve(a, jacobi, ...) on a pool: the whole iteration loop in one fork-join.
  CgResult SolveThreaded(const BlockSparseMatrix& a, bool jacobi, const Eigen::VectorXd& b,
                         Eigen::VectorXd& x, const CgOptions& options, ThreadPool& pool);
  Eigen::VectorXd r_, z_, p_, q_, inv_diag_;
  std::vector<double> chunk_sums_;  // SolveThreaded: p . q, r . r, r . z per dot chunk
};

class CholmodSolver {
 public:
  CholmodSolver();
  ~CholmodSolver();
  CholmodSolver(const CholmodSolver&) = delete;
  CholmodSolver& operator=(const CholmodSolver&) = delete;

  /// Symbolic analysis of A's pattern (lower triangle). Call again only if the pattern changes.
  void Analyze(const BlockSparseMatrix& a);
  /// Numeric factorisation A = L L^T with A's current values (pattern as analysed). Returns
  /// false, keeping no factor, if A is not positive definite.
  bool Factorize(const BlockSparseMatrix& a);
  /// x = A^-1 b with the last factor.
  void Solve(const Eigen::VectorXd& b, Eigen::VectorXd& x);
  /// X = A^-1 B for the k columns of B (n x k) with the last factor, in one CHOLMOD call (the
  /// supernodal triangular solves run on all columns at once, BLAS-3). For the compliance
  /// W = H A^-1 H^T of a few constraint rows (pliant::inverse). Allocates when k grows.
  void SolveMany(const Eigen::MatrixXd& b, Eigen::MatrixXd& x);

  bool analyzed() const;
  bool has_factor() const;
  int num_analyses() const { return num_analyses_; }
  int num_factorizations() const { return num_factorizations_; }
  double factor_nonzeros() const;  ///< nnz(L)
  /// Wall-clock time spent so far in Analyze and in Factorize (s), for the benchmarks' split.
  double analysis_seconds() const { return analysis_seconds_; }
  double factorization_seconds() const { return factorization_seconds_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int num_analyses_ = 0;
  int num_factorizations_ = 0;
  double analysis_seconds_ = 0, factorization_seconds_ = 0;
};

struct FactorPcgOptions {
  double tolerance = 1e-10;     ///< CG stop on |r| / |b|
  int max_iterations = 50;      ///< then refactorise and solve directly
  int refactor_iterations = 8;  ///< refactorise at the next solve once CG needs this many
};

struct FactorPcgResult {
  int iterations = 0;         ///< CG iterations (0 for a direct solve after refactorising)
  bool refactorized = false;  ///< this solve computed a new factor
  bool ok = true;             ///< false if the matrix could not be factorised
  double relative_residual = 0;
};

class FactorPcgSolver {
 public:
  explicit FactorPcgSolver(FactorPcgOptions options = {}) : options_(options) {}
  FactorPcgResult Solve(const BlockSparseMatrix& a, const Eigen::VectorXd& b, Eigen::VectorXd& x);
  int num_refactorizations() const { return cholmod_.num_factorizations(); }
  const CholmodSolver& cholmod() const { return cholmod_; }
  const FactorPcgOptions& options() const { return options_; }
  /// Changes the CG tolerance for the next solves (inexact Newton).
  void set_tolerance(double tolerance) { options_.tolerance = tolerance; }

 private:
  FactorPcgOptions options_;
  CholmodSolver cholmod_;
  ConjugateGradient cg_;
  bool refactor_next_ = true;
};

}  // namespace pliant::fem

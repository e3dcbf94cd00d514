// Implicit (backward) Euler with Rayleigh damping, one linearised solve per step, with the
// semantics of SOFA's EulerImplicitSolver (so SOFA scenes reproduce) [Baraff & Witkin 1998]:
//   (1 + h alpha_m) M + h (h + alpha_k) K ) dv = h ( f(x, v) - (h + alpha_k) K v - alpha_m M v )
//   v <- v + dv,   x <- x + h v
// with K = -df/dx (corotational tangent at x, as SOFA's TetrahedronFEMForceField), h = dt,
// alpha_m = rayleighMass (1/s), alpha_k = rayleighStiffness (s); fixed dofs are projected out.
// The step never throws: a linear solver that did not converge is reported in StepReport.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/linear_solvers.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/thread_pool.h"

namespace pliant::fem {

enum class LinearSolverKind {
  kCg,         ///< assembled CG (SOFA's CGLinearSolver semantics with cg options)
  kCholmod,    ///< CHOLMOD refactorised every step
  kFactorPcg,  ///< CG preconditioned by the last CHOLMOD factor, refactorised when needed
};

struct ImplicitEulerOptions {
  double dt = 0.01;                 ///< s
  double rayleigh_stiffness = 0.1;  ///< alpha_k (s)
  double rayleigh_mass = 0.1;       ///< alpha_m (1/s)
  LinearSolverKind linear_solver = LinearSolverKind::kCg;
  CgOptions cg{25, 3.1622776601683795e-5, 1e-9};  ///< SOFA's iterations 25, tolerance 1e-9
  bool jacobi = false;                            ///< Jacobi preconditioner for kCg
  FactorPcgOptions factor_pcg;
  /// Threads for the element pass and the matrix products (<= 0: hardware_concurrency()),
  /// used with linear_solver kCg only (CHOLMOD's BLAS threads would be oversubscribed). 1 (the
  /// default) runs the serial code; every count gives the same result exactly (each sum is
  /// formed in the serial order). Opt in only on an otherwise idle machine: a step's ~130
  /// barriers (5 per CG iteration) each wait for the other thread, so beside one busy process
  /// two threads ran at about half the one-thread speed (docs/fem.md).
  int num_threads = 1;
};

struct StepReport {
  int linear_iterations = 0;
  bool linear_converged = true;  ///< false: CG hit its cap / factorisation failed
  bool refactorized = false;
  int inverted_elements = 0;
  double force_seconds = 0;     ///< rotations, forces and element stiffness (one pass)
  double assembly_seconds = 0;  ///< K v, right-hand side, mass and constraints
  double solve_seconds = 0;     ///< linear solve
};

class ImplicitEulerSolver {
 public:
  ImplicitEulerSolver(SoftBody& body, const ImplicitEulerOptions& options);
  /// Advances state by dt. No allocation, no throw.
  StepReport Step(SoftBodyState& state);
  const ImplicitEulerOptions& options() const { return options_; }
  int num_refactorizations() const;

 private:
  SoftBody& body_;
  ImplicitEulerOptions options_;
  BlockSparseMatrix a_;
  Eigen::VectorXd f_, b_, dv_, kv_, fd_;
  ConjugateGradient cg_;
  CholmodSolver cholmod_;
  FactorPcgSolver factor_pcg_;
  std::unique_ptr<ThreadPool> pool_;  // null for one thread
};

}  // namespace pliant::fem

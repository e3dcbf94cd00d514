// The inverse problem projected into constraint space with the Schur complement
// [Ficuciello et al. 2018, Sec. III, eq. 5; Coevoet et al. 2017; Duriez, "Control of elastic
// soft robots based on real-time finite element method", ICRA 2013]:
//
//   delta = W lambda + delta_free,   W = h^2 H A^-1 H^T,
//
// with A the factorised system matrix of the FEM step: quasi-statically (h = 1, what this
// module's components do) the tangent stiffness K(x_k) = -df/dx at the equilibrium x_k (fixed
// dofs replaced by the identity, so they do not move); dynamically the implicit-Euler matrix
// (1 + h a_m) M + h (h + a_k) K, with scale = h^2 (library only).
//
// Only the blocks the QP needs are formed: Y = A^-1 H_a^T by one (multi-column) CHOLMOD solve
// per actuator row on the sparse factor (never a dense inverse of A), then W_aa = H_a Y (na x na)
// and W_ea = H_e Y (ne x na). W_ee is not formed.
//
// Free motion, quasi-static: at x_k the body carries its own loads plus the actuator forces
// H_a^T lambda_k. Removing the actuators leaves the residual r = f(x_k) - H_a^T lambda_k, whose
// Newton step dx_free = K^-1 r is the (linearised) motion without actuation; then
//   delta_free = H (x_k + dx_free)     (absolute values of the rows, m),
// and for any lambda the linear prediction of the rows is H x(lambda) ~ W lambda + delta_free
// (exact at lambda = lambda_k up to the equilibrium residual).
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/implicit_euler.h"
#include "pliant/fem/linear_solvers.h"
#include "pliant/fem/soft_body.h"
#include "pliant/inverse/constraint_rows.h"

namespace pliant::inverse {

/// What the QP loop needs from one FEM linearisation.
struct ComplianceBlocks {
  Eigen::MatrixXd w_aa;           ///< na x na (m/N), symmetric positive semidefinite
  Eigen::MatrixXd w_ea;           ///< ne x na (m/N)
  Eigen::VectorXd actuator_free;  ///< na, h_a(x_k + dx_free) (m)
  Eigen::VectorXd effector_free;  ///< ne, h_e(x_k + dx_free) (m)
  Eigen::VectorXd actuator_now;   ///< na, h_a(x_k) (m)
  Eigen::VectorXd effector_now;   ///< ne, h_e(x_k) (m)
  Eigen::VectorXd lambda;         ///< na, actuator forces at x_k (N)
  std::uint64_t fem_step = 0;     ///< which FEM update produced it (1, 2, ...)
  bool valid = false;             ///< false: the factorisation failed (K not definite)
};

/// W_aa, W_ea = H_a Y, H_e Y with Y = scale A^-1 H_a^T, by `factor` (holding A's factor).
/// Fixed dofs are zeroed in the right-hand sides (their identity rows then give Y = 0 there).
/// `y` is workspace (3N x na).
void ComputeComplianceBlocks(fem::CholmodSolver& factor, const std::vector<int>& fixed_dofs,
                             const ConstraintRows& actuators, const ConstraintRows& effectors,
                             double scale, Eigen::MatrixXd& y, Eigen::MatrixXd& w_aa,
                             Eigen::MatrixXd& w_ea);

struct LinearizationTimings {
  double factor_seconds = 0;      ///< forces, tangent assembly and CHOLMOD factorisation
  double compliance_seconds = 0;  ///< the na + 1 solves and the products with H
};

/// The quasi-static linearisation of a SoftBody at an equilibrium (see the top of the file).
class QuasiStaticLinearization {
 public:
  /// `body` must outlive this object; its pattern is analysed once here.
  QuasiStaticLinearization(fem::SoftBody& body, fem::TangentKind tangent);
  /// The body's point loads must be the base loads plus the actuator forces H_a^T lambda.
  /// Returns false (out->valid = false) when K(x) cannot be factorised. No throw.
  bool Update(const Eigen::VectorXd& x, const ConstraintRows& actuators,
              const ConstraintRows& effectors, const Eigen::VectorXd& lambda,
              ComplianceBlocks* out);
  const LinearizationTimings& timings() const { return timings_; }
  const fem::CholmodSolver& factor() const { return cholmod_; }

 private:
  fem::SoftBody& body_;
  fem::TangentKind tangent_;
  fem::BlockSparseMatrix k_;
  fem::CholmodSolver cholmod_;
  Eigen::VectorXd f_, dx_, x_free_;
  Eigen::MatrixXd y_;
  LinearizationTimings timings_;
};

/// The dynamic case (eq. 5 with h = dt): one implicit-Euler step of fem::ImplicitEulerSolver
/// (same matrix, right-hand side and Rayleigh damping, CHOLMOD) split into its free part and the
/// response to the actuator forces acting during the step:
///   A = (1 + h a_m) M + h (h + a_k) K(x),  b = h f(x, v) - h (h + a_k) K v - h a_m M v,
///   dv = A^-1 (b + h H_a^T lambda),  x' = x + h (v + dv),
/// so that H x' = W lambda + delta_free exactly (the step is linear in lambda), with
///   W = h^2 H A^-1 H^T,  delta_free = H (x + h (v + A^-1 b)).
/// The body's loads must not include the actuators. Library only (the components are static).
class ImplicitEulerLinearization {
 public:
  ImplicitEulerLinearization(fem::SoftBody& body, const fem::ImplicitEulerOptions& options);
  /// Assembles and factorises A at `state`, computes W and delta_free. False (out->valid
  /// false) when A cannot be factorised. No throw.
  bool Update(const fem::SoftBodyState& state, const ConstraintRows& actuators,
              const ConstraintRows& effectors, ComplianceBlocks* out);
  /// Update in two parts, for rows that depend on the free motion (contacts detected there):
  /// FreeMotion assembles and factorises A at `state` and returns false if it cannot;
  /// x_free() is then x + h (v + A^-1 b). Compliance forms the blocks of the rows at it.
  bool FreeMotion(const fem::SoftBodyState& state);
  const Eigen::VectorXd& x_free() const { return x_free_; }
  void Compliance(const fem::SoftBodyState& state, const ConstraintRows& actuators,
                  const ConstraintRows& effectors, ComplianceBlocks* out);
  /// Completes the step of the last Update with the forces lambda (no further solve):
  /// dv = dv_free + h Y lambda, Y = A^-1 H_a^T. `state` must be the one given to Update.
  void Step(const Eigen::VectorXd& lambda, fem::SoftBodyState& state) const;

 private:
  fem::SoftBody& body_;
  fem::ImplicitEulerOptions options_;
  fem::BlockSparseMatrix a_;
  fem::CholmodSolver cholmod_;
  Eigen::VectorXd f_, b_, kv_, fd_, dv_free_, x_free_;
  Eigen::MatrixXd y_;
};

}  // namespace pliant::inverse

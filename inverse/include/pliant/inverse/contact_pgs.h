// A Lagrangian contact solver on the constraint-space model delta = W lambda + delta_free
// (compliance.h): projected Gauss-Seidel for the box-constrained linear complementarity problem
// [Jourdan, Alart & Jean 1998; Duriez et al., "Realistic haptic rendering of interacting
// deformable objects in virtual environments", IEEE TVCG 2006]. For each row i,
//
//   lo_i <= lambda_i <= hi_i,   and   delta_i >= 0 if lambda_i = lo_i,
//                                     delta_i <= 0 if lambda_i = hi_i,
//                                     delta_i  = 0 in between,
//
// so a unilateral contact (lo = 0, hi = +inf, delta = the gap, m) pushes only while touching,
// and a fingertip that would have to pull loses contact (lambda = 0, gap > 0). Rows are swept
// in index order (deterministic):  lambda_i <- clamp(lambda_i - delta_i / W_ii, lo_i, hi_i).
// Converges for W symmetric positive definite (a Gauss-Seidel sweep on a convex QP). Never
// throws: a zero diagonal keeps its lambda_i at its bound and is reported in `degenerate_rows`.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace pliant::inverse {

struct PgsOptions {
  int max_iterations = 1000;  ///< sweeps
  double tolerance = 1e-12;   ///< on the complementarity residual, relative to |delta_free|_inf
};

struct PgsResult {
  Eigen::VectorXd lambda;  ///< forces (N)
  Eigen::VectorXd delta;   ///< W lambda + delta_free (m)
  int iterations = 0;
  double residual = 0;     ///< largest complementarity violation (m), see ComplementarityResidual
  bool converged = false;
  int degenerate_rows = 0;
};

/// Solves from the initial guess `lambda0` (clamped to the bounds; empty: zero).
PgsResult SolveContactPgs(const Eigen::MatrixXd& w, const Eigen::VectorXd& delta_free,
                          const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                          const Eigen::VectorXd& lambda0, const PgsOptions& options = {});

/// The unilateral LCP  0 <= lambda  _|_  delta = W lambda + delta_free >= 0  for W symmetric
/// positive definite, solved exactly by block principal pivoting [Judice & Pires, "A block
/// principal pivoting algorithm for large-scale strictly monotone linear complementarity
/// problems", Computers & OR 1994]: for the set F of pushing rows, W_FF lambda_F =
/// -delta_free_F (Cholesky), lambda = 0 elsewhere; the rows with lambda_F < 0 or delta < 0
/// elsewhere change sides, all at once while their count falls (up to 3 tries more), else the
/// one of largest index (Murty's rule, which terminates for definite W). Each pivot costs one
/// factorisation of W_FF; far fewer than PGS's sweeps when many rows are strongly coupled (a
/// whole face on a support). `pushing0` (size n, non-zero: in F) is the first guess (empty:
/// the rows with delta_free < 0). Converged: every condition holds to `tolerance` times
/// |delta_free|_inf; not converged when W_FF is not numerically definite or the pivot cap
/// (10 n + 10) is reached (lambda, delta then from the last set).
PgsResult SolveUnilateralLcp(const Eigen::MatrixXd& w, const Eigen::VectorXd& delta_free,
                             const std::vector<char>& pushing0 = {},
                             double tolerance = 1e-12);

/// Coulomb friction [Jean, "The non-smooth contact dynamics method", CMAME 1999; Duriez et al.
/// 2006; SOFA's UnilateralConstraintResolutionWithFriction]: contact c owns rows 3c (normal: the
/// gap, m, lambda_n >= 0) and 3c + 1, 3c + 2 (two tangents: the slip of the object point
/// relative to the rigid one over the step, m, and the friction force lambda_t, N) with
///   0 <= lambda_n  complementary to  delta_n >= 0,
///   |lambda_t| <= mu_c lambda_n;  delta_t = 0 if |lambda_t| < mu_c lambda_n (stick), else
///   lambda_t = -mu_c lambda_n delta_t / |delta_t| (slide: friction opposes the slip).
/// Non-smooth Gauss-Seidel over the contacts in index order: the normal row projected on
/// lambda_n >= 0, then the 2x2 tangent block solved and projected on the disc of radius
/// mu_c lambda_n. mu = 0 is frictionless (lambda_t = 0).
PgsResult SolveCoulombPgs(const Eigen::MatrixXd& w, const Eigen::VectorXd& delta_free,
                          const Eigen::VectorXd& mu, const Eigen::VectorXd& lambda0,
                          const PgsOptions& options = {});

/// The largest violation of the Coulomb conditions above, as a distance (m): penetration of a
/// separated contact, |delta_n| of a pushing one, the slip of a sticking one, and the part of a
/// sliding one's slip that is not opposite its friction force.
double CoulombResidual(const Eigen::VectorXd& lambda, const Eigen::VectorXd& delta,
                       const Eigen::VectorXd& mu);

/// The largest violation of the conditions above, as a distance (m): for each row, |delta_i|
/// where lambda_i is strictly inside, max(0, -delta_i) at lo, max(0, delta_i) at hi.
double ComplementarityResidual(const Eigen::VectorXd& lambda, const Eigen::VectorXd& delta,
                               const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);

}  // namespace pliant::inverse

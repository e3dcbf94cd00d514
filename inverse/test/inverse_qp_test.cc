// The inverse QP on the FEM's compliance: a reachable target is met exactly by the linear model
// and, iterating the linearisation, by the nonlinear FEM; an unreachable one gives the
// constrained least-squares optimum, checked against brute-force enumeration of active sets.
#include "pliant/inverse/inverse_qp.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdio>

#include "inverse_test_util.h"

namespace pliant::inverse {
namespace {

using testing::Block;

struct BlockProblem {
  Block b;
  fem::SoftBodyState s;
  ComplianceBlocks c;
  std::unique_ptr<QuasiStaticLinearization> lin;
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(3);
  BlockProblem() : s(b.body->RestState()) {
    lin = std::make_unique<QuasiStaticLinearization>(*b.body, fem::TangentKind::kExact);
    Relinearize();
  }
  void Relinearize() {
    EXPECT_EQ(b.Equilibrium(lambda, s).status, fem::NewtonStatus::kConverged);
    EXPECT_TRUE(lin->Update(s.x, b.actuators, b.effectors, lambda, &c));
  }
  InverseQpInput Input(const Eigen::VectorXd& targets, const ActuatorLimits& l) const {
    InverseQpInput in;
    in.blocks = &c;
    in.targets = targets;
    in.weights = Eigen::VectorXd::Ones(targets.size());
    in.actuator_rest = b.actuators.Evaluate(b.body->RestState().x);
    in.limits.assign(3, l);
    return in;
  }
};

TEST(InverseQp, AReachableTargetIsMetByTheLinearModelAndThenByTheFem) {
  BlockProblem st;
  const Eigen::VectorXd lambda_star = Eigen::Vector3d(0.02, 0.01, 0.03);  // N: about 3 mm of bending
  const Eigen::VectorXd targets = st.c.w_ea * lambda_star + st.c.effector_free;
  ActuatorLimits l;
  l.min_force = 0;
  l.max_force = 1;
  InverseQpInput in = st.Input(targets, l);
  QpSolver qp;
  QpResult r = qp.Solve(BuildInverseQp(in));
  ASSERT_EQ(r.status, QpStatus::kOptimal) << r.detail;
  EXPECT_LT((r.x - lambda_star).norm(), 1e-6 * lambda_star.norm());
  EXPECT_LT((Predict(in, r.x).effectors - targets).lpNorm<Eigen::Infinity>(), 1e-9);  // m

  // The nonlinear FEM: a target that the FEM reaches (the equilibrium under lambda_star, as a
  // planner's reachable goal), approached from rest by the QP on the linear model, applied,
  // relinearised at the new equilibrium and solved again (Gauss-Newton on the inverse problem,
  // which converges quadratically for a zero-residual goal). The first error is the
  // linearisation's (second order in the motion, here 3 mm: ~0.1 mm); after 5 iterations it is
  // at the forward solves' accuracy, so 1e-9 m (Newton stops at |f| <= 1e-11 |f_ext|, which
  // for a compliance of 1e-1 m/N and loads of 1e-2 N is ~1e-14 m).
  fem::SoftBodyState goal = st.s;
  ASSERT_EQ(st.b.Equilibrium(lambda_star, goal).status, fem::NewtonStatus::kConverged);
  const Eigen::VectorXd reachable = st.b.effectors.Evaluate(goal.x);
  in = st.Input(reachable, l);
  r = qp.Solve(BuildInverseQp(in));
  std::vector<double> errors;
  for (int it = 0; it < 5; ++it) {
    st.lambda = r.x;
    st.Relinearize();
    errors.push_back((st.b.effectors.Evaluate(st.s.x) - reachable).template lpNorm<Eigen::Infinity>());
    in = st.Input(reachable, l);
    r = qp.Solve(BuildInverseQp(in));
    ASSERT_EQ(r.status, QpStatus::kOptimal);
  }
  EXPECT_LT((r.x - lambda_star).norm(), 1e-8 * lambda_star.norm());
  std::printf("effector error after each Gauss-Newton iteration (m):");
  for (double e : errors) std::printf(" %.3g", e);
  std::printf("\n");
  EXPECT_GT(errors[0], 1e-6);   // the linear model alone is not exact (large deformation)
  EXPECT_LT(errors[0], 1e-3);
  EXPECT_LT(errors[2], 1e-3 * errors[0]);  // quadratic convergence
  EXPECT_LT(errors.back(), 1e-9);
}

// Brute force over the active sets of a small bound- and row-constrained QP: each of the n
// bounds and n rows is inactive, at its lower or at its upper value (3^(2n) cases); each case
// is an equality-constrained QP solved by its KKT system; the best feasible objective wins.
double BruteForceQp(const QpProblem& p, Eigen::VectorXd* best_x) {
  const int n = static_cast<int>(p.gradient.size());
  const int m = static_cast<int>(p.rows.rows());
  const int k = n + m;
  int cases = 1;
  for (int i = 0; i < k; ++i) cases *= 3;
  double best = std::numeric_limits<double>::infinity();
  for (int c = 0; c < cases; ++c) {
    std::vector<int> s(k);
    for (int i = 0, v = c; i < k; ++i, v /= 3) s[i] = v % 3;
    std::vector<Eigen::VectorXd> a;
    std::vector<double> b;
    bool ok = true;
    for (int i = 0; i < k && ok; ++i) {
      if (s[i] == 0) continue;
      Eigen::VectorXd row = i < n ? Eigen::VectorXd(Eigen::VectorXd::Unit(n, i))
                                  : Eigen::VectorXd(p.rows.row(i - n).transpose());
      const double value = i < n ? (s[i] == 1 ? p.lower[i] : p.upper[i])
                                 : (s[i] == 1 ? p.row_lower[i - n] : p.row_upper[i - n]);
      ok = std::isfinite(value);
      a.push_back(row);
      b.push_back(value);
    }
    if (!ok || static_cast<int>(a.size()) > n) continue;
    const int q = static_cast<int>(a.size());
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(n + q, n + q);
    Eigen::VectorXd rhs(n + q);
    kkt.topLeftCorner(n, n) = p.hessian;
    rhs.head(n) = -p.gradient;
    for (int j = 0; j < q; ++j) {
      kkt.block(0, n + j, n, 1) = a[j];
      kkt.block(n + j, 0, 1, n) = a[j].transpose();
      rhs[n + j] = b[j];
    }
    const Eigen::VectorXd sol = kkt.completeOrthogonalDecomposition().solve(rhs);
    const Eigen::VectorXd x = sol.head(n);
    if ((kkt * sol - rhs).norm() > 1e-9 * (1 + rhs.norm())) continue;  // inconsistent case
    const double tol = 1e-10;
    for (int i = 0; i < n && ok; ++i) ok = x[i] >= p.lower[i] - tol && x[i] <= p.upper[i] + tol;
    const Eigen::VectorXd ax = p.rows * x;
    for (int i = 0; i < m && ok; ++i)
      ok = ax[i] >= p.row_lower[i] - tol && ax[i] <= p.row_upper[i] + tol;
    if (!ok) continue;
    const double f = 0.5 * x.dot(p.hessian * x) + p.gradient.dot(x);
    if (f < best) {
      best = f;
      *best_x = x;
    }
  }
  return best;
}

TEST(InverseQp, AnUnreachableTargetGivesTheConstrainedLeastSquaresOptimum) {
  BlockProblem st;
  // Every effector 3 cm along +x and 1 cm down: far beyond what 0.4 N per finger can do.
  Eigen::VectorXd targets = st.c.effector_free;
  for (int i = 0; i < targets.size(); i += 3) targets[i] += 0.03, targets[i + 2] -= 0.01;
  for (double max_stroke : {1.0, 4e-3}) {  // without, then with an active stroke limit
    ActuatorLimits l;
    l.min_force = 0;
    l.max_force = 0.4;
    l.max_displacement = max_stroke;
    const InverseQpInput in = st.Input(targets, l);
    const QpProblem p = BuildInverseQp(in);
    QpSolver qp;
    const QpResult r = qp.Solve(p);
    ASSERT_TRUE(r.status == QpStatus::kOptimal) << QpStatusName(r.status) << " " << r.detail;
    Eigen::VectorXd x_ref;
    const double f_ref = BruteForceQp(p, &x_ref);
    const double f = 0.5 * r.x.dot(p.hessian * r.x) + p.gradient.dot(r.x);
    EXPECT_NEAR(f, f_ref, 1e-10 * std::abs(f_ref)) << max_stroke;
    EXPECT_LT((r.x - x_ref).norm(), 1e-6 * (1 + x_ref.norm())) << r.x.transpose() << " vs "
                                                               << x_ref.transpose();
    // Something is at a limit, and the remaining error is what the least squares leaves.
    const InversePrediction pred = Predict(in, r.x);
    EXPECT_GT(pred.residual, 1e-3);
    EXPECT_NEAR(0.5 * pred.residual * pred.residual,
                f + 0.5 * (st.c.effector_free - targets).squaredNorm(), 1e-12);
    if (max_stroke < 1) {
      EXPECT_NEAR(pred.strokes.maxCoeff(), max_stroke, 1e-9);
    }
  }
}

TEST(InverseQp, VariationLimitsNarrowTheBoundsAndCrossingBoundsCollapse) {
  BlockProblem st;
  ActuatorLimits l;
  l.min_force = 0;
  l.max_force = 1;
  l.max_force_step = 0.1;
  l.min_displacement = -0.01;
  l.max_displacement = 0.02;
  l.max_displacement_step = 1e-3;
  InverseQpInput in = st.Input(st.c.effector_free, l);
  in.lambda_prev = Eigen::Vector3d(0.5, 0.05, 1.5);  // the third is outside [0, 1] by > 0.1
  in.stroke_prev = Eigen::Vector3d(0.0, 0.0195, -0.05);
  const QpProblem p = BuildInverseQp(in);
  EXPECT_DOUBLE_EQ(p.lower[0], 0.4);
  EXPECT_DOUBLE_EQ(p.upper[0], 0.6);
  EXPECT_DOUBLE_EQ(p.lower[1], 0.0);
  EXPECT_DOUBLE_EQ(p.upper[1], 0.15);
  EXPECT_DOUBLE_EQ(p.lower[2], 1.0);
  EXPECT_DOUBLE_EQ(p.upper[2], 1.0);
  const Eigen::VectorXd offset = st.c.actuator_free - in.actuator_rest;
  EXPECT_NEAR(p.row_lower[0], -1e-3 - offset[0], 1e-15);
  EXPECT_NEAR(p.row_upper[1], 0.02 - offset[1], 1e-15);
  EXPECT_NEAR(p.row_lower[1], 0.0185 - offset[1], 1e-15);
  EXPECT_NEAR(p.row_lower[2], -0.01 - offset[2], 1e-15);
  EXPECT_NEAR(p.row_upper[2], -0.01 - offset[2], 1e-15);
}

TEST(InverseQp, TheEnergyTermPicksTheLeastEffortAmongEqualErrors) {
  // No effector rows: every lambda is optimal for the error; epsilon > 0 picks lambda = 0, the
  // least actuation energy, inside bounds that allow it.
  BlockProblem st;
  ComplianceBlocks c = st.c;
  c.w_ea.resize(0, 3);
  c.effector_free.resize(0);
  InverseQpInput in;
  in.blocks = &c;
  in.targets.resize(0);
  in.weights.resize(0);
  in.actuator_rest = c.actuator_free;
  in.limits.assign(3, ActuatorLimits{-1, 1});
  in.epsilon = 1e-3;
  QpSolver qp;
  const QpResult r = qp.Solve(BuildInverseQp(in));
  EXPECT_LT(r.x.norm(), 1e-12);
}

}  // namespace
}  // namespace pliant::inverse

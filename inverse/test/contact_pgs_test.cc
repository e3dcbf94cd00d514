// Projected Gauss-Seidel on the contact LCP, against brute-force enumeration of every
// active set (the LCP of a positive definite W has exactly one solution).
#include "pliant/inverse/contact_pgs.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <limits>
#include <random>

#include "inverse_test_util.h"

namespace pliant::inverse {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Each row at its lower bound, at its upper bound or free (delta_i = 0): 3^n cases; the one that
// satisfies every sign condition is the solution.
Eigen::VectorXd BruteForceLcp(const Eigen::MatrixXd& w, const Eigen::VectorXd& q,
                              const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  const int n = static_cast<int>(q.size());
  int cases = 1;
  for (int i = 0; i < n; ++i) cases *= 3;
  Eigen::VectorXd best;
  int found = 0;
  for (int c = 0; c < cases; ++c) {
    std::vector<int> s(n);
    for (int i = 0, v = c; i < n; ++i, v /= 3) s[i] = v % 3;  // 0 free, 1 lo, 2 hi
    bool ok = true;
    Eigen::VectorXd lambda = Eigen::VectorXd::Zero(n);
    std::vector<int> free;
    for (int i = 0; i < n; ++i) {
      if (s[i] == 1) ok = ok && std::isfinite(lo[i]), lambda[i] = lo[i];
      if (s[i] == 2) ok = ok && std::isfinite(hi[i]), lambda[i] = hi[i];
      if (s[i] == 0) free.push_back(i);
    }
    if (!ok) continue;
    // Free rows: W_ff lambda_f = -(q_f + W_fb lambda_b).
    Eigen::VectorXd fixed_part = q;
    for (int i = 0; i < n; ++i)
      if (s[i] != 0) fixed_part += w.col(i) * lambda[i];
    if (!free.empty()) {
      Eigen::MatrixXd wff(free.size(), free.size());
      Eigen::VectorXd rhs(free.size());
      for (size_t a = 0; a < free.size(); ++a) {
        rhs[a] = -fixed_part[free[a]];
        for (size_t b = 0; b < free.size(); ++b) wff(a, b) = w(free[a], free[b]);
      }
      const Eigen::VectorXd lf = wff.ldlt().solve(rhs);
      for (size_t a = 0; a < free.size(); ++a) lambda[free[a]] = lf[a];
    }
    const Eigen::VectorXd delta = w * lambda + q;
    const double tol = 1e-12;
    for (int i = 0; i < n && ok; ++i) {
      if (s[i] == 0) ok = lambda[i] >= lo[i] - tol && lambda[i] <= hi[i] + tol;
      if (s[i] == 1) ok = delta[i] >= -tol;
      if (s[i] == 2) ok = delta[i] <= tol;
    }
    if (ok) {
      if (found == 0) best = lambda;
      ++found;
    }
  }
  EXPECT_GE(found, 1);
  return best;
}

TEST(ContactPgs, UnilateralContactsMatchBruteForce) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 5;
    Eigen::MatrixXd a(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) a(i, j) = g(rng);
    const Eigen::MatrixXd w = a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
    Eigen::VectorXd q(n);
    for (int i = 0; i < n; ++i) q[i] = g(rng);
    const Eigen::VectorXd lo = Eigen::VectorXd::Zero(n);
    const Eigen::VectorXd hi = Eigen::VectorXd::Constant(n, kInfinity);
    PgsOptions o;
    o.max_iterations = 100000;
    const PgsResult r = SolveContactPgs(w, q, lo, hi, {}, o);
    ASSERT_TRUE(r.converged) << trial << " residual " << r.residual;
    const Eigen::VectorXd ref = BruteForceLcp(w, q, lo, hi);
    EXPECT_LT((r.lambda - ref).norm(), 1e-8 * (1 + ref.norm())) << trial;
    // Some contacts touch and some separate in these draws.
    EXPECT_GE(r.lambda.minCoeff(), 0.0);
  }
}

TEST(ContactPgs, BoxBoundsMatchBruteForceAndTheResultIsDeterministic) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  const int n = 4;
  Eigen::MatrixXd a(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) a(i, j) = g(rng);
  const Eigen::MatrixXd w = a * a.transpose() + 0.2 * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd q = 3 * Eigen::VectorXd::NullaryExpr(n, [&]() { return g(rng); });
  const Eigen::VectorXd lo = Eigen::Vector4d(0, -0.5, -kInfinity, 0);
  const Eigen::VectorXd hi = Eigen::Vector4d(0.3, 0.5, kInfinity, kInfinity);
  PgsOptions o;
  o.max_iterations = 100000;
  const PgsResult r1 = SolveContactPgs(w, q, lo, hi, {}, o);
  const PgsResult r2 = SolveContactPgs(w, q, lo, hi, {}, o);
  ASSERT_TRUE(r1.converged);
  EXPECT_EQ(r1.lambda, r2.lambda);  // bitwise: fixed sweep order
  EXPECT_EQ(r1.iterations, r2.iterations);
  const Eigen::VectorXd ref = BruteForceLcp(w, q, lo, hi);
  EXPECT_LT((r1.lambda - ref).norm(), 1e-8 * (1 + ref.norm()));
  EXPECT_LE(ComplementarityResidual(r1.lambda, r1.delta, lo, hi), 1e-12 * q.lpNorm<Eigen::Infinity>());
}

TEST(ContactPgs, AFingertipThatWouldPullLosesContactOnTheFem) {
  testing::Block b;
  QuasiStaticLinearization lin(*b.body, fem::TangentKind::kExact);
  ComplianceBlocks c;
  ASSERT_TRUE(lin.Update(b.body->RestState().x, b.actuators, b.effectors, Eigen::VectorXd::Zero(3),
                         &c));
  // Three fingertips held still on the block (W from the FEM). Along a row's push direction d
  // the gap is g = h(x) - s (s: the fingertip's position), and a push lambda >= 0 moves the body
  // away: g = W lambda + g_free. Fingertips 0 and 2 start 2 mm inside the body (g_free < 0),
  // fingertip 1 5 mm away from it.
  const Eigen::VectorXd gap_free = Eigen::Vector3d(-2e-3, 5e-3, -2e-3);
  const PgsResult r = SolveContactPgs(c.w_aa, gap_free, Eigen::VectorXd::Zero(3),
                                      Eigen::VectorXd::Constant(3, kInfinity), {});
  ASSERT_TRUE(r.converged);
  EXPECT_GT(r.lambda[0], 0);
  EXPECT_GT(r.lambda[2], 0);
  EXPECT_EQ(r.lambda[1], 0.0);  // separated: no force
  EXPECT_GT(r.delta[1], 0.0);
  EXPECT_NEAR(r.delta[0], 0.0, 1e-15);
  EXPECT_NEAR(r.delta[2], 0.0, 1e-15);
}

TEST(ContactPgs, ZeroDiagonalIsReportedNotThrown) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(2, 2);
  w(0, 0) = 1;
  const PgsResult r = SolveContactPgs(w, Eigen::Vector2d(-1, 1), Eigen::Vector2d::Zero(),
                                      Eigen::Vector2d::Constant(kInfinity), {});
  EXPECT_EQ(r.degenerate_rows, 1);
  EXPECT_NEAR(r.lambda[0], 1.0, 1e-15);
  EXPECT_EQ(r.lambda[1], 0.0);
}

}  // namespace
}  // namespace pliant::inverse

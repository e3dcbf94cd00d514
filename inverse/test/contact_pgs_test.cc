// Projected Gauss-Seidel on the contact LCP, against brute-force enumeration of every
// active set (the LCP of a positive definite W has exactly one solution).
#include "pliant/inverse/contact_pgs.h"

#include <gtest/gtest.h>

#include <cstdio>

#include <Eigen/Dense>
#include <limits>
#include <cmath>
#include <random>
#include <string>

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

TEST(UnilateralLcp, PrincipalPivotingMatchesBruteForceAndBeatsGaussSeidelOnCoupledRows) {
  std::mt19937 rng(17);
  std::normal_distribution<double> g;
  const Eigen::VectorXd lo8 = Eigen::VectorXd::Zero(8);
  const Eigen::VectorXd hi8 = Eigen::VectorXd::Constant(8, kInfinity);
  int pivots = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 8;
    Eigen::MatrixXd a(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) a(i, j) = g(rng);
    // Half the draws strongly coupled: a rank-one part dominating (one face on a support).
    Eigen::MatrixXd w = a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
    if (trial % 2) w += 100 * Eigen::MatrixXd::Ones(n, n);
    Eigen::VectorXd q(n);
    for (int i = 0; i < n; ++i) q[i] = g(rng);
    const PgsResult r = SolveUnilateralLcp(w, q);
    ASSERT_TRUE(r.converged) << trial << " residual " << r.residual;
    pivots += r.iterations;
    const Eigen::VectorXd ref = BruteForceLcp(w, q, lo8, hi8);
    EXPECT_LT((r.lambda - ref).norm(), 1e-10 * (1 + ref.norm())) << trial;
    EXPECT_LT(r.residual, 1e-12 * q.lpNorm<Eigen::Infinity>());
    // From another first guess (every row pushing): the same unique solution.
    const PgsResult all = SolveUnilateralLcp(w, q, std::vector<char>(n, 1));
    ASSERT_TRUE(all.converged);
    EXPECT_LT((all.lambda - ref).norm(), 1e-10 * (1 + ref.norm())) << trial;
  }
  std::printf("principal pivoting: %.1f pivots per problem of 8 rows\n", pivots / 40.0);
  // 25 rows along a face on a support, all pushing, coupled as an elastic chain's compliance
  // (W = L^-1, L = tridiag(-1, 2.01, -1)): exact in a few pivots where Gauss-Seidel needs
  // thousands of sweeps.
  const int m = 25;
  Eigen::MatrixXd chain = 2.01 * Eigen::MatrixXd::Identity(m, m);
  for (int i = 0; i + 1 < m; ++i) chain(i, i + 1) = chain(i + 1, i) = -1;
  const Eigen::MatrixXd face = chain.inverse();
  const Eigen::VectorXd q = -Eigen::VectorXd::Ones(m);
  const PgsResult exact = SolveUnilateralLcp(face, q);
  ASSERT_TRUE(exact.converged);
  EXPECT_LE(exact.iterations, 5);
  PgsOptions o;
  o.max_iterations = 100;
  const PgsResult sweeps =
      SolveContactPgs(face, q, Eigen::VectorXd::Zero(m), Eigen::VectorXd::Constant(m, kInfinity),
                      {}, o);
  EXPECT_FALSE(sweeps.converged);  // 100 sweeps are not enough
  std::printf("25 coupled rows: %d pivots; Gauss-Seidel residual after 100 sweeps %.2e\n",
              exact.iterations, sweeps.residual);
}

TEST(UnilateralLcp, ASingularBlockIsReportedNotThrown) {
  // Two identical rows: W_FF singular once both push.
  const Eigen::Matrix2d w = Eigen::Matrix2d::Ones();
  const PgsResult r = SolveUnilateralLcp(w, Eigen::Vector2d(-1, -1));
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.degenerate_rows, 1);
  EXPECT_TRUE(r.lambda.allFinite());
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

// ---------------------------------------------------------------------------- Coulomb

// The Coulomb conditions of contact c, checked here without the library's residual.
void ExpectCoulomb(const Eigen::VectorXd& lambda, const Eigen::VectorXd& delta,
                   const Eigen::VectorXd& mu, double tol, const std::string& what) {
  for (Eigen::Index c = 0; c < mu.size(); ++c) {
    const double ln = lambda[3 * c], dn = delta[3 * c];
    const Eigen::Vector2d lt = lambda.segment<2>(3 * c + 1), dt = delta.segment<2>(3 * c + 1);
    EXPECT_GE(ln, 0.0) << what << " contact " << c;
    EXPECT_LE(lt.norm(), mu[c] * ln * (1 + 1e-9) + 1e-15) << what << " contact " << c;
    if (ln == 0) {
      EXPECT_GE(dn, -tol) << what << " contact " << c << ": separated but penetrating";
      continue;
    }
    EXPECT_NEAR(dn, 0.0, tol) << what << " contact " << c << ": pushing but not touching";
    if (lt.norm() < mu[c] * ln * (1 - 1e-6)) {
      EXPECT_LT(dt.norm(), tol) << what << " contact " << c << ": sticks but slips";
    } else if (dt.norm() > tol) {
      // Slides: the slip is opposite the friction force.
      EXPECT_LT(dt.normalized().dot(lt.normalized()), -1 + 1e-6) << what << " contact " << c;
    }
  }
}

TEST(CoulombPgs, OneDecoupledContactSeparatesSticksOrSlidesAsCoulombSays) {
  // W = diag(wn, wt, wt): lambda_n = max(0, -dn / wn); stick lambda_t = -dt / wt inside the
  // cone, else lambda_t = -mu lambda_n dt / |dt|.
  const Eigen::Matrix3d w = Eigen::Vector3d(2.0, 3.0, 3.0).asDiagonal();
  const Eigen::VectorXd mu = Eigen::VectorXd::Constant(1, 0.5);
  struct Case {
    Eigen::Vector3d free, expected;
  };
  const Case cases[] = {
      {{1e-3, 2e-3, 0}, {0, 0, 0}},                 // separated
      {{-2e-3, 3e-4, -3e-4}, {1e-3, -1e-4, 1e-4}},  // |lambda_t| 1.41e-4 < 5e-4: sticks
      {{-2e-3, 3e-3, 4e-3}, {1e-3, -3e-4, -4e-4}},  // 1.67e-3 > 5e-4: slides on the cone
  };
  for (const Case& k : cases) {
    PgsOptions o;
    o.max_iterations = 100;
    const PgsResult r = SolveCoulombPgs(w, k.free, mu, {}, o);
    ASSERT_TRUE(r.converged) << k.free.transpose();
    EXPECT_LT((r.lambda - k.expected).norm(), 1e-12) << r.lambda.transpose();
  }
}

// One contact with a full W: the solution is either separated, sticking (W lambda = -delta_free)
// or sliding on the cone at an angle phi, found here by scanning phi and refining its root.
Eigen::Vector3d BruteForceOneContact(const Eigen::Matrix3d& w, const Eigen::Vector3d& q,
                                     double mu) {
  if (q[0] >= 0) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d stick = w.ldlt().solve(-q);
  if (stick[0] > 0 && stick.tail<2>().norm() <= mu * stick[0]) return stick;
  // Sliding: lambda = ln (1, mu cos phi, mu sin phi); delta_n = 0 fixes ln; the slip must be
  // opposite (cos phi, sin phi): its component along the perpendicular vanishes.
  auto lambda_at = [&](double phi) {
    const Eigen::Vector3d dir(1, mu * std::cos(phi), mu * std::sin(phi));
    const double ln = -q[0] / w.row(0).dot(dir);
    return Eigen::Vector3d(ln * dir);
  };
  auto side = [&](double phi) {
    const Eigen::Vector3d d = w * lambda_at(phi) + q;
    return -std::sin(phi) * d[1] + std::cos(phi) * d[2];
  };
  Eigen::Vector3d best = Eigen::Vector3d::Constant(std::nan(""));
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    double a = 2 * M_PI * i / n, b = 2 * M_PI * (i + 1) / n;
    if ((side(a) > 0) == (side(b) > 0)) continue;
    for (int k = 0; k < 60; ++k) {
      const double m = 0.5 * (a + b);
      ((side(m) > 0) == (side(a) > 0) ? a : b) = m;
    }
    const Eigen::Vector3d l = lambda_at(a);
    const Eigen::Vector3d d = w * l + q;
    const double along = std::cos(a) * d[1] + std::sin(a) * d[2];
    if (l[0] > 0 && along < 0) best = l;  // slip opposite the force
  }
  return best;
}

TEST(CoulombPgs, OneCoupledContactMatchesABruteForceScanOfTheCone) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  int slid = 0, stuck = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Eigen::Matrix3d a;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) a(i, j) = g(rng);
    const Eigen::Matrix3d w = 0.3 * a * a.transpose() + Eigen::Matrix3d::Identity();
    Eigen::Vector3d q(-std::abs(g(rng)), 0.4 * g(rng), 0.4 * g(rng));
    const double mu = 0.2 + 0.6 * std::abs(g(rng)) / 3;
    PgsOptions o;
    o.max_iterations = 100000;
    o.tolerance = 1e-13;
    const PgsResult r = SolveCoulombPgs(w, q, Eigen::VectorXd::Constant(1, mu), {}, o);
    ASSERT_TRUE(r.converged) << trial << " residual " << r.residual;
    const Eigen::Vector3d ref = BruteForceOneContact(w, q, mu);
    ASSERT_TRUE(ref.allFinite()) << trial;
    EXPECT_LT((r.lambda - ref).norm(), 1e-8 * (1 + ref.norm())) << trial;
    ExpectCoulomb(r.lambda, w * r.lambda + q, Eigen::VectorXd::Constant(1, mu), 1e-10,
                  "trial " + std::to_string(trial));
    (r.lambda.tail<2>().norm() >= mu * r.lambda[0] * (1 - 1e-9) ? slid : stuck) += 1;
  }
  EXPECT_GT(slid, 5);  // both regimes drawn
  EXPECT_GT(stuck, 5);
}

TEST(CoulombPgs, SeveralCoupledContactsMeetTheCoulombConditions) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 20; ++trial) {
    const int m = 4, n = 3 * m;
    Eigen::MatrixXd a(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) a(i, j) = g(rng);
    // Diagonally dominant coupling, as W of nearby contacts on one body.
    const Eigen::MatrixXd w = 0.05 * a * a.transpose() + Eigen::MatrixXd::Identity(n, n);
    Eigen::VectorXd q(n), mu(m);
    for (int i = 0; i < n; ++i) q[i] = g(rng);
    for (int c = 0; c < m; ++c) mu[c] = 0.3 + 0.1 * c;
    PgsOptions o;
    o.max_iterations = 100000;
    o.tolerance = 1e-12;
    const PgsResult r = SolveCoulombPgs(w, q, mu, {}, o);
    ASSERT_TRUE(r.converged) << trial << " residual " << r.residual;
    ExpectCoulomb(r.lambda, w * r.lambda + q, mu, 1e-10, "trial " + std::to_string(trial));
    const PgsResult again = SolveCoulombPgs(w, q, mu, {}, o);
    EXPECT_EQ(again.lambda, r.lambda);  // bitwise: fixed sweep order
  }
}

TEST(CoulombPgs, FrictionlessIsTheUnilateralLcp) {
  std::mt19937 rng(9);
  std::normal_distribution<double> g;
  const int m = 3, n = 3 * m;
  Eigen::MatrixXd a(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) a(i, j) = g(rng);
  const Eigen::MatrixXd w = 0.1 * a * a.transpose() + Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd q(n);
  for (int i = 0; i < n; ++i) q[i] = g(rng);
  PgsOptions o;
  o.max_iterations = 100000;
  const PgsResult r = SolveCoulombPgs(w, q, Eigen::VectorXd::Zero(m), {}, o);
  ASSERT_TRUE(r.converged);
  // The normal rows alone: the unilateral LCP on W's normal block.
  Eigen::MatrixXd wn(m, m);
  Eigen::VectorXd qn(m);
  for (int i = 0; i < m; ++i) {
    qn[i] = q[3 * i];
    for (int j = 0; j < m; ++j) wn(i, j) = w(3 * i, 3 * j);
  }
  const Eigen::VectorXd ref = BruteForceLcp(wn, qn, Eigen::VectorXd::Zero(m),
                                            Eigen::VectorXd::Constant(m, kInfinity));
  for (int i = 0; i < m; ++i) {
    EXPECT_NEAR(r.lambda[3 * i], ref[i], 1e-9 * (1 + ref.norm()));
    EXPECT_EQ(r.lambda[3 * i + 1], 0.0);
    EXPECT_EQ(r.lambda[3 * i + 2], 0.0);
  }
}

}  // namespace
}  // namespace pliant::inverse

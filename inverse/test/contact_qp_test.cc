// The inverse QP with unilateral contacts (contact_qp.h). Checked against brute force: the
// result is complementary, and it is optimal for every contact set it is feasible for (so no
// flip of a contact state, alone or together, improves it: local optimality of the MPCC, since
// each QP(S) is convex); the global optimum over all 2^nc contact sets is enumerated to count
// how often the local one is global. With the actuator forces held, the contact forces are the
// contact LCP's (projected Gauss-Seidel); without contacts the problem is the plain inverse QP;
// on the FEM block's compliance a wall stops a target pushed through it.
#include "pliant/inverse/contact_qp.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdio>
#include <random>

#include "inverse_test_util.h"
#include "pliant/inverse/contact_pgs.h"

namespace pliant::inverse {
namespace {

/// A random linear model: W (na + nc) symmetric positive definite, effectors W_e.
struct RandomModel {
  ComplianceBlocks blocks;
  ContactBlocks contacts;
  InverseQpInput input;
  Eigen::MatrixXd w_full, w_e_full;

  RandomModel(int na, int nc, int ne, std::mt19937& rng) {
    std::normal_distribution<double> n01;
    const int n = na + nc;
    Eigen::MatrixXd m(n, n);
    for (int i = 0; i < m.size(); ++i) m.data()[i] = n01(rng);
    w_full = 1e-3 * (m * m.transpose() + 0.2 * Eigen::MatrixXd::Identity(n, n));  // m/N
    w_e_full.resize(ne, n);
    for (int i = 0; i < w_e_full.size(); ++i) w_e_full.data()[i] = 1e-3 * n01(rng);
    blocks.w_aa = w_full.topLeftCorner(na, na);
    blocks.w_ea = w_e_full.leftCols(na);
    blocks.actuator_free = Eigen::VectorXd::Zero(na);
    blocks.effector_free = Eigen::VectorXd::Zero(ne);
    blocks.actuator_now = blocks.actuator_free;
    blocks.effector_now = blocks.effector_free;
    blocks.lambda = Eigen::VectorXd::Zero(na);
    blocks.valid = true;
    contacts.w_cc = w_full.bottomRightCorner(nc, nc);
    contacts.w_ca = w_full.bottomLeftCorner(nc, na);
    contacts.w_ec = w_e_full.rightCols(nc);
    contacts.gap_free.resize(nc);
    // Some rows start penetrating (the free motion goes through the shape), some open.
    for (int c = 0; c < nc; ++c) contacts.gap_free[c] = 1e-3 * n01(rng);
    input.blocks = &blocks;
    input.targets.resize(ne);
    for (int i = 0; i < ne; ++i) input.targets[i] = 3e-3 * n01(rng);
    input.weights = Eigen::VectorXd::Ones(ne);
    input.actuator_rest = Eigen::VectorXd::Zero(na);
    ActuatorLimits l;
    l.min_force = 0;
    l.max_force = 2;
    input.limits.assign(static_cast<size_t>(na), l);
    input.epsilon = 1e-4;
  }
};

/// The optimum of QP(S) from a cold solver, or +inf when QP(S) is infeasible.
double SubsetOptimum(const RandomModel& m, const std::vector<char>& s) {
  QpProblem p;
  BuildInverseContactQp(m.input, m.contacts, s, &p);
  QpSolver qp;
  const QpResult r = qp.Solve(p);
  if (r.status != QpStatus::kOptimal) return std::numeric_limits<double>::infinity();
  const Eigen::Index na = m.blocks.w_aa.rows();
  return InverseContactObjective(m.input, m.contacts, r.x.head(na), r.x.tail(m.contacts.size()));
}

TEST(InverseContactQp, ResultIsComplementaryAndOptimalOnEveryContactSetItIsFeasibleFor) {
  std::mt19937 rng(7);
  int problems = 0, global = 0, flips = 0;
  for (int trial = 0; trial < 150; ++trial) {
    const int na = 1 + trial % 3, nc = 2 + trial % 5, ne = 2 + trial % 4;
    RandomModel m(na, nc, ne, rng);
    QpSolver qp;
    const ContactQpResult r = SolveInverseContactQp(m.input, m.contacts, {}, qp);
    if (r.status == ContactQpStatus::kInfeasibleRelaxed) continue;  // bounds cannot hold S
    ASSERT_EQ(r.status, ContactQpStatus::kOptimal) << "trial " << trial;
    ++problems;
    flips += r.rounds - 1;
    const double scale = 1e-12 + 1e-9 * std::abs(r.objective);
    // Complementary: 0 <= lambda_c _|_ g >= 0 (to round-off of the m-sized gaps).
    EXPECT_LT(r.complementarity, 1e-12) << "trial " << trial;
    EXPECT_GE(r.lambda_c.minCoeff(), 0.0);
    // The branches at the point: pushing rows in S, open rows out, rows with neither force nor
    // gap either way. The point is feasible for each; it must be their optimum.
    std::vector<int> biactive;
    std::vector<char> s(static_cast<size_t>(nc));
    const double ftol = 1e-9 * std::max(1.0, r.lambda_c.lpNorm<Eigen::Infinity>());
    for (int c = 0; c < nc; ++c) {
      const bool pushing = r.lambda_c[c] > ftol, open = r.gaps[c] > 1e-12;
      s[c] = pushing;
      if (!pushing && !open) biactive.push_back(c);
    }
    for (int mask = 0; mask < (1 << biactive.size()); ++mask) {
      for (size_t k = 0; k < biactive.size(); ++k) s[biactive[k]] = (mask >> k) & 1;
      EXPECT_GE(SubsetOptimum(m, s), r.objective - scale) << "trial " << trial << " mask " << mask;
    }
    // Never below the global optimum over all contact sets, and how often equal to it.
    double best = std::numeric_limits<double>::infinity();
    for (int mask = 0; mask < (1 << nc); ++mask) {
      for (int c = 0; c < nc; ++c) s[c] = (mask >> c) & 1;
      best = std::min(best, SubsetOptimum(m, s));
    }
    EXPECT_GE(r.objective, best - scale) << "trial " << trial;
    if (r.objective <= best + scale) ++global;
  }
  std::printf("%d problems: the local optimum is global on %d; %d contact-set changes\n",
              problems, global, flips);
  EXPECT_GE(problems, 120);
  EXPECT_GT(flips, problems / 2);  // the first guess is often wrong: the moves are exercised
}

TEST(InverseContactQp, HeldActuatorForcesGiveTheContactLcpForces) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    RandomModel m(2, 5, 3, rng);
    const Eigen::Vector2d held(0.3, 1.1);
    for (int i = 0; i < 2; ++i) m.input.limits[i].min_force = m.input.limits[i].max_force = held[i];
    QpSolver qp;
    const ContactQpResult r = SolveInverseContactQp(m.input, m.contacts, {}, qp);
    ASSERT_EQ(r.status, ContactQpStatus::kOptimal) << "trial " << trial;
    EXPECT_LT((r.lambda_a - held).norm(), 1e-12);
    // The LCP of the contacts alone under those forces has a unique solution (W_cc definite).
    PgsOptions o;
    o.max_iterations = 100000;
    o.tolerance = 1e-15;
    const Eigen::VectorXd free = m.contacts.gap_free + m.contacts.w_ca * held;
    const PgsResult lcp = SolveContactPgs(m.contacts.w_cc, free, Eigen::VectorXd::Zero(5),
                                          Eigen::VectorXd::Constant(5, kInf), {}, o);
    ASSERT_TRUE(lcp.converged);
    EXPECT_LT((r.lambda_c - lcp.lambda).lpNorm<Eigen::Infinity>(),
              1e-8 * std::max(1.0, lcp.lambda.lpNorm<Eigen::Infinity>()))
        << "trial " << trial;
  }
}

TEST(InverseContactQp, WithoutContactsItIsThePlainInverseQp) {
  std::mt19937 rng(3);
  RandomModel m(3, 0, 4, rng);
  QpSolver a, b;
  const ContactQpResult r = SolveInverseContactQp(m.input, m.contacts, {}, a);
  const QpResult plain = b.Solve(BuildInverseQp(m.input));
  ASSERT_EQ(r.status, ContactQpStatus::kOptimal);
  ASSERT_EQ(plain.status, QpStatus::kOptimal);
  EXPECT_LT((r.lambda_a - plain.x).norm(), 1e-12 * (1 + plain.x.norm()));
  EXPECT_EQ(r.rounds, 1);
}

TEST(InverseContactQp, AWallOnTheFemBlockStopsATargetPushedThroughIt) {
  // The held block of the other inverse tests; a rigid wall 0.2 mm inside its x = 0 face, on
  // the upper half (preloaded: the free motion penetrates it). The target asks the top corner
  // (0, 0, 0.1) 3 mm towards -x, through the wall: the QP stops it at the wall, and the wall's
  // forces are the physical response to the fingertip forces chosen (the contact LCP's).
  testing::Block b;
  fem::SoftBodyState s = b.body->RestState();
  QuasiStaticLinearization lin(*b.body, fem::TangentKind::kExact);
  ConstraintRows rows = b.actuators;
  std::vector<int> wall_nodes;
  for (int k = 3; k < b.nz; ++k)
    for (int j = 0; j < b.ny; ++j) wall_nodes.push_back(b.Node(0, j, k));
  for (int node : wall_nodes) rows.rows.push_back(VertexRow(node, fem::Vec3::UnitX()));
  const double wall = 0.0002;
  ComplianceBlocks all;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(rows.size());
  ASSERT_TRUE(lin.Update(s.x, rows, b.effectors, zero, &all));
  const int na = b.actuators.size(), nc = static_cast<int>(wall_nodes.size());
  ComplianceBlocks blocks;
  blocks.w_aa = all.w_aa.topLeftCorner(na, na);
  blocks.w_ea = all.w_ea.leftCols(na);
  blocks.actuator_free = all.actuator_free.head(na);
  blocks.effector_free = all.effector_free;
  blocks.actuator_now = all.actuator_now.head(na);
  blocks.effector_now = all.effector_now;
  blocks.lambda = Eigen::VectorXd::Zero(na);
  blocks.valid = true;
  ContactBlocks c;
  c.w_cc = all.w_aa.bottomRightCorner(nc, nc);
  c.w_ca = all.w_aa.bottomLeftCorner(nc, na);
  c.w_ec = all.w_ea.rightCols(nc);
  c.gap_free = all.actuator_free.tail(nc).array() - wall;
  InverseQpInput in;
  in.blocks = &blocks;
  in.targets = blocks.effector_free;
  in.targets[0] -= 0.003;  // corner 0's x
  in.weights = Eigen::VectorXd::Zero(in.targets.size());
  in.weights[0] = 1;
  in.actuator_rest = b.actuators.Evaluate(b.body->RestState().x);
  ActuatorLimits l;
  l.min_force = -1;  // the fingertips may pull too (glued pads): the wall alone stops the motion
  l.max_force = 1;
  in.limits.assign(3, l);
  in.epsilon = 1e-6;
  QpSolver qp;
  const ContactQpResult r = SolveInverseContactQp(in, c, {}, qp);
  ASSERT_EQ(r.status, ContactQpStatus::kOptimal) << ContactQpStatusName(r.status);
  EXPECT_LT(r.complementarity, 1e-12);
  // The wall holds the face (no row below it), and its forces are the LCP's under lambda_a.
  EXPECT_GE(r.gaps.minCoeff(), -1e-12);
  PgsOptions o;
  o.max_iterations = 100000;
  o.tolerance = 1e-15;
  const PgsResult lcp = SolveContactPgs(c.w_cc, c.gap_free + c.w_ca * r.lambda_a,
                                        Eigen::VectorXd::Zero(nc),
                                        Eigen::VectorXd::Constant(nc, kInf), {}, o);
  ASSERT_TRUE(lcp.converged);
  EXPECT_LT((r.lambda_c - lcp.lambda).lpNorm<Eigen::Infinity>(),
            1e-7 * std::max(1e-3, lcp.lambda.lpNorm<Eigen::Infinity>()));
  std::printf("wall forces: %d of %d rows push, largest %.4g N\n",
              static_cast<int>((r.lambda_c.array() > 0).count()), nc, r.lambda_c.maxCoeff());
  // The corner node itself sits on the wall's top row: at the wall, not at its target.
  InversePrediction pred;
  PredictWithContacts(in, c, r.lambda_a, r.lambda_c, &pred);
  const double corner_x = pred.effectors[0];
  EXPECT_NEAR(corner_x, wall, 1e-9);
  // Without the wall the same actuators reach the target (the wall is what stops it).
  QpSolver free_qp;
  const QpResult unconstrained = free_qp.Solve(BuildInverseQp(in));
  ASSERT_EQ(unconstrained.status, QpStatus::kOptimal);
  EXPECT_NEAR(Predict(in, unconstrained.x).effectors[0], in.targets[0], 1e-6);
}

}  // namespace
}  // namespace pliant::inverse

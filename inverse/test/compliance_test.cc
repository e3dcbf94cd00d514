// The compliance W = H K^-1 H^T and the free motion, against a dense inverse of K, against
// finite differences of the nonlinear forward simulation, and its symmetry / definiteness.
#include "pliant/inverse/compliance.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "inverse_test_util.h"

namespace pliant::inverse {
namespace {

using testing::Block;

TEST(Compliance, SolveManyMatchesOneSolvePerColumn) {
  Block b;
  fem::BlockSparseMatrix k = b.body->MakeMatrix();
  Eigen::VectorXd f(b.body->num_dofs());
  b.body->ComputeForceAndStiffness(b.body->RestState().x, f, 1.0, k);
  b.body->FinishSystem(0.0, k);
  fem::CholmodSolver chol;
  ASSERT_TRUE(chol.Factorize(k));
  const Eigen::MatrixXd rhs = Eigen::MatrixXd::Random(b.body->num_dofs(), 5);
  Eigen::MatrixXd many;
  chol.SolveMany(rhs, many);
  for (int c = 0; c < 5; ++c) {
    Eigen::VectorXd one;
    chol.Solve(rhs.col(c), one);
    EXPECT_LT((many.col(c) - one).norm(), 1e-14 * one.norm()) << c;
  }
}

TEST(Compliance, MatchesADenseInverseAndIsSymmetricPositive) {
  Block b;
  fem::SoftBodyState s = b.body->RestState();
  const Eigen::VectorXd lambda = Eigen::Vector3d(0.3, 0.2, 0.25);
  ASSERT_EQ(b.Equilibrium(lambda, s).status, fem::NewtonStatus::kConverged);
  QuasiStaticLinearization lin(*b.body, fem::TangentKind::kExact);
  ComplianceBlocks c;
  ASSERT_TRUE(lin.Update(s.x, b.actuators, b.effectors, lambda, &c));

  // Independent: the dense tangent with the fixed dofs removed, inverted by Eigen's LU.
  fem::BlockSparseMatrix k = b.body->MakeMatrix();
  Eigen::VectorXd f(b.body->num_dofs());
  b.body->ComputeForce(s.x, f);
  b.body->AssembleStiffness(1.0, fem::TangentKind::kExact, k);
  const int n = b.body->num_dofs();
  Eigen::MatrixXd dense(n, n);
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd e = Eigen::VectorXd::Unit(n, j), col(n);
    k.Multiply(e, col);
    dense.col(j) = col;
  }
  std::vector<bool> fixed(n, false);
  for (int d : b.body->fixed_dofs()) fixed[d] = true;
  std::vector<int> free;
  for (int i = 0; i < n; ++i)
    if (!fixed[i]) free.push_back(i);
  Eigen::MatrixXd kff(free.size(), free.size());
  for (size_t i = 0; i < free.size(); ++i)
    for (size_t j = 0; j < free.size(); ++j) kff(i, j) = dense(free[i], free[j]);
  const Eigen::MatrixXd kinv = kff.fullPivLu().inverse();
  auto restrict_rows = [&](const ConstraintRows& rows) {
    const Eigen::MatrixXd ht = rows.TransposeDense(n);
    Eigen::MatrixXd out(free.size(), rows.size());
    for (size_t i = 0; i < free.size(); ++i) out.row(i) = ht.row(free[i]);
    return out;
  };
  const Eigen::MatrixXd ha = restrict_rows(b.actuators), he = restrict_rows(b.effectors);
  const Eigen::MatrixXd w_aa = ha.transpose() * kinv * ha;
  const Eigen::MatrixXd w_ea = he.transpose() * kinv * ha;
  EXPECT_LT((c.w_aa - w_aa).norm(), 1e-9 * w_aa.norm()) << c.w_aa << "\n" << w_aa;
  EXPECT_LT((c.w_ea - w_ea).norm(), 1e-9 * w_ea.norm());

  // Symmetric to round-off, positive definite (three independent pushes).
  EXPECT_LT((c.w_aa - c.w_aa.transpose()).norm(), 1e-13 * c.w_aa.norm());
  const Eigen::VectorXd eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(c.w_aa).eigenvalues();
  EXPECT_GT(eig.minCoeff(), 0.0) << eig.transpose();
  // Magnitude: a point force on a 4 cm block of E = 7.5 kPa moves it mm per 0.1 N.
  EXPECT_GT(c.w_aa(0, 0), 1e-3);
  EXPECT_LT(c.w_aa(0, 0), 1.0);
}

TEST(Compliance, MatchesFiniteDifferencesOfTheForwardSimulation) {
  Block b;
  fem::SoftBodyState s0 = b.body->RestState();
  const Eigen::VectorXd lambda = Eigen::Vector3d(0.4, 0.1, 0.3);  // N, large deformation
  ASSERT_EQ(b.Equilibrium(lambda, s0).status, fem::NewtonStatus::kConverged);
  ASSERT_GT((s0.x - b.body->RestState().x).lpNorm<Eigen::Infinity>(), 5e-3);  // not small
  QuasiStaticLinearization lin(*b.body, fem::TangentKind::kExact);
  ComplianceBlocks c;
  ASSERT_TRUE(lin.Update(s0.x, b.actuators, b.effectors, lambda, &c));

  const double h = 1e-4;  // N
  for (int j = 0; j < 3; ++j) {
    fem::SoftBodyState sp = s0, sm = s0;
    ASSERT_EQ(b.Equilibrium(lambda + h * Eigen::VectorXd::Unit(3, j), sp).status,
              fem::NewtonStatus::kConverged);
    ASSERT_EQ(b.Equilibrium(lambda - h * Eigen::VectorXd::Unit(3, j), sm).status,
              fem::NewtonStatus::kConverged);
    const Eigen::VectorXd da = (b.actuators.Evaluate(sp.x) - b.actuators.Evaluate(sm.x)) / (2 * h);
    const Eigen::VectorXd de = (b.effectors.Evaluate(sp.x) - b.effectors.Evaluate(sm.x)) / (2 * h);
    EXPECT_LT((da - c.w_aa.col(j)).norm(), 1e-5 * c.w_aa.col(j).norm()) << j;
    EXPECT_LT((de - c.w_ea.col(j)).norm(), 1e-5 * c.w_ea.col(j).norm()) << j;
  }
  // The free motion: the prediction at the applied lambda is the equilibrium itself, and at
  // lambda = 0 the linear model is off by the curvature only (second order in lambda).
  EXPECT_LT((c.w_ea * lambda + c.effector_free - b.effectors.Evaluate(s0.x)).norm(), 1e-10);
  EXPECT_LT((c.w_aa * lambda + c.actuator_free - b.actuators.Evaluate(s0.x)).norm(), 1e-10);
  fem::SoftBodyState s_half = s0;
  ASSERT_EQ(b.Equilibrium(0.9 * lambda, s_half).status, fem::NewtonStatus::kConverged);
  fem::SoftBodyState s_near = s0;
  ASSERT_EQ(b.Equilibrium(0.99 * lambda, s_near).status, fem::NewtonStatus::kConverged);
  const double err_10 =
      (c.w_ea * (0.9 * lambda) + c.effector_free - b.effectors.Evaluate(s_half.x)).norm();
  const double err_1 =
      (c.w_ea * (0.99 * lambda) + c.effector_free - b.effectors.Evaluate(s_near.x)).norm();
  EXPECT_GT(err_10, 0);
  EXPECT_NEAR(err_10 / err_1, 100.0, 10.0);  // quadratic: 10x the step, 100x the error
}

TEST(Compliance, ATrianglePointIsTheBarycentricCombinationOfItsVertices) {
  // H is linear in the weights: W(tri, tri) = sum_ij w_i w_j W(v_i, v_j) for one direction.
  Block b;
  const auto boundary = fem::ExtractBoundary(b.mesh).triangles;
  fem::Triangle tri{-1, -1, -1};
  for (const fem::Triangle& t : boundary) {  // a side triangle high on the block (x = 0.04)
    bool side = true;
    for (int v : t) side = side && b.mesh.points[v].x() > 0.039 && b.mesh.points[v].z() > 0.05;
    if (side) {
      tri = t;
      break;
    }
  }
  ASSERT_GE(tri[0], 0);
  const fem::Vec3 n = OutwardTriangleNormal(b.mesh.points, boundary, tri);
  EXPECT_TRUE(n.isApprox(fem::Vec3(1, 0, 0), 1e-12));
  const fem::Vec3 w(0.2, 0.5, 0.3);
  ConstraintRows rows;
  rows.rows.push_back(TriangleRow(tri, w, -n));
  for (int v : tri) rows.rows.push_back(VertexRow(v, -n));
  QuasiStaticLinearization lin(*b.body, fem::TangentKind::kExact);
  ComplianceBlocks c;
  ASSERT_TRUE(lin.Update(b.body->RestState().x, rows, b.effectors, Eigen::VectorXd::Zero(4), &c));
  const Eigen::Matrix3d wv = c.w_aa.bottomRightCorner<3, 3>();
  EXPECT_NEAR(c.w_aa(0, 0), w.dot(wv * w), 1e-12 * c.w_aa(0, 0));
  EXPECT_LT((c.w_ea.col(0) - c.w_ea.rightCols<3>() * w).norm(), 1e-12 * c.w_ea.norm());
}

TEST(Compliance, FixedDofsDoNotMoveAndCarryNoCompliance) {
  Block b;
  // An actuator on a fixed base node has no compliance at all.
  ConstraintRows rows = b.actuators;
  rows.rows.push_back(VertexRow(b.Node(1, 1, 0), fem::Vec3(0, 0, 1)));
  QuasiStaticLinearization lin(*b.body, fem::TangentKind::kExact);
  ComplianceBlocks c;
  ASSERT_TRUE(lin.Update(b.body->RestState().x, rows, b.effectors, Eigen::VectorXd::Zero(4), &c));
  EXPECT_EQ(c.w_aa.row(3).norm(), 0.0);
  EXPECT_EQ(c.w_aa.col(3).norm(), 0.0);
  EXPECT_EQ(c.w_ea.col(3).norm(), 0.0);
  EXPECT_GT(c.w_aa(0, 0), 0.0);
}

TEST(Compliance, AFreeBodyIsReportedNotThrown) {
  Block b;
  b.body->SetFixedNodes({});
  QuasiStaticLinearization lin(*b.body, fem::TangentKind::kExact);
  ComplianceBlocks c;
  EXPECT_FALSE(lin.Update(b.body->RestState().x, b.actuators, b.effectors,
                          Eigen::VectorXd::Zero(3), &c));
  EXPECT_FALSE(c.valid);
}

}  // namespace
}  // namespace pliant::inverse

namespace pliant::inverse {
namespace {

TEST(Compliance, ImplicitEulerStepIsLinearInTheForcesAndMatchesTheFemSolver) {
  // The dynamic W = h^2 H A^-1 H^T: the prediction W lambda + delta_free is the implicit-Euler
  // step with the forces (to round-off), and that step is fem::ImplicitEulerSolver's.
  testing::Block b;
  fem::ImplicitEulerOptions o;
  o.dt = 0.01;
  o.rayleigh_mass = 0.1;
  o.rayleigh_stiffness = 0.05;
  o.linear_solver = fem::LinearSolverKind::kCholmod;
  fem::SoftBodyState s = b.body->RestState();
  b.body->SetGravity(fem::Vec3(0, 0, -9.81));
  {  // move a little first, so that v != 0 and K is not the rest one
    fem::ImplicitEulerSolver warm(*b.body, o);
    for (int i = 0; i < 5; ++i) warm.Step(s);
  }
  ImplicitEulerLinearization lin(*b.body, o);
  ComplianceBlocks c;
  ASSERT_TRUE(lin.Update(s, b.actuators, b.effectors, &c));
  const Eigen::VectorXd lambda = Eigen::Vector3d(0.3, 0.1, 0.2);
  fem::SoftBodyState mine = s;
  lin.Step(lambda, mine);
  // The FEM solver's step with the same forces as point loads.
  std::vector<fem::PointForce> loads;
  for (int i = 0; i < 3; ++i) b.actuators.rows[i].AppendForces(lambda[i], loads);
  b.body->SetPointForces(loads);
  fem::SoftBodyState ref = s;
  fem::ImplicitEulerSolver solver(*b.body, o);
  solver.Step(ref);
  const double motion = (ref.x - s.x).norm();
  EXPECT_GT(motion, 1e-5);
  EXPECT_LT((mine.x - ref.x).norm(), 1e-10 * motion);
  EXPECT_LT((mine.v - ref.v).norm(), 1e-10 * ref.v.norm());
  EXPECT_LT((c.w_ea * lambda + c.effector_free - b.effectors.Evaluate(ref.x)).norm(), 1e-10 * motion);
  EXPECT_LT((c.w_aa * lambda + c.actuator_free - b.actuators.Evaluate(ref.x)).norm(), 1e-10 * motion);
  // Symmetric, positive definite, and much stiffer than the static compliance (inertia).
  EXPECT_LT((c.w_aa - c.w_aa.transpose()).norm(), 1e-13 * c.w_aa.norm());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(c.w_aa).eigenvalues().minCoeff(), 0.0);
  QuasiStaticLinearization statics(*b.body, fem::TangentKind::kCorotational);
  ComplianceBlocks cs;
  ASSERT_TRUE(statics.Update(s.x, b.actuators, b.effectors, Eigen::VectorXd::Zero(3), &cs));
  EXPECT_LT(c.w_aa(0, 0), cs.w_aa(0, 0));
}

}  // namespace
}  // namespace pliant::inverse

// Whole-body verification against analytic solutions: uniaxial compression, cantilever
// bending (with a mesh-refinement study), a cylinder pressed on the table.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>

#include "fem_test_util.h"
#include "pliant/fem/boundary_conditions.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

using testing::Material;

// Block [0,1]x[0,1]x[0,2] on rollers at z = 0 (z fixed; x, y of the origin and y of (1,0,0)
// fixed against rigid motions), compressed by a dead traction p on z = 2. For linear
// elasticity and for the corotated energy of polar/svd (P = R sigma(S - I), linear in S), the
// exact solution is homogeneous: eps_zz = -p/E, eps_xx = eps_yy = nu p/E, for any p.
void UniaxialCheck(FemMethod method, double strain, double tolerance) {
  const double young = 1e5, nu = 0.3, p = strain * young;
  const TetMesh mesh = MakeRegularGridTetMesh({4, 4, 7}, {0, 0, 0}, {1, 1, 2});
  SoftBody body(mesh, Material(method, young, nu), LumpedMassFromDensity(mesh, 1000));
  std::vector<int> dofs;
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    const Vec3& q = mesh.points[i];
    if (q.z() < 1e-9) dofs.push_back(3 * static_cast<int>(i) + 2);
    if (q.norm() < 1e-9)
      dofs.insert(dofs.end(), {3 * static_cast<int>(i), 3 * static_cast<int>(i) + 1});
    if ((q - Vec3(1, 0, 0)).norm() < 1e-9) dofs.push_back(3 * static_cast<int>(i) + 1);
  }
  body.AddFixedDofs(dofs);
  body.SetPointForces(testing::TractionLoads(
      mesh, [](const Vec3& q) { return q.z() > 2 - 1e-9; }, Vec3(0, 0, -p)));
  SoftBodyState state = body.RestState();
  StaticNewtonOptions options;
  options.force_tolerance = 1e-11;
  options.displacement_tolerance = 1e-12;
  StaticNewtonSolver solver(body, options);
  const NewtonReport r = solver.Solve(state);
  ASSERT_EQ(r.status, NewtonStatus::kConverged) << FemMethodName(method);
  double worst = 0;
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    const Vec3& q = mesh.points[i];
    const Vec3 exact(q.x() * (1 + nu * strain), q.y() * (1 + nu * strain), q.z() * (1 - strain));
    worst = std::max(worst, (state.x.segment<3>(3 * i) - exact).lpNorm<Eigen::Infinity>());
  }
  // Relative to the largest displacement, 2 * strain.
  EXPECT_LT(worst / (2 * strain), tolerance)
      << FemMethodName(method) << " strain " << strain << ", " << r.iterations << " iterations";
}

TEST(Elasticity, UniaxialCompressionSmallStrain) {
  for (FemMethod m : {FemMethod::kSmall, FemMethod::kPolar, FemMethod::kSvd})
    UniaxialCheck(m, 0.01, 1e-9);
  // large: the QR frames of sheared tets rotate by O(strain), an O(strain) relative error.
  UniaxialCheck(FemMethod::kLarge, 0.01, 2e-2);
}

TEST(Elasticity, UniaxialCompressionLargeStrain) {
  // 30 % compression: Newton must handle the rotation nonlinearity; still exact.
  for (FemMethod m : {FemMethod::kPolar, FemMethod::kSvd}) UniaxialCheck(m, 0.3, 1e-8);
}

// Cantilever [0,10]x[0,1]x[0,1] clamped at x = 0, shear traction at x = 10 of total P in -z.
// Returns the mean z displacement of the tip face nodes.
double CantileverTip(int cells_across, double load) {
  const int nx = 10 * cells_across + 1, ny = cells_across + 1;
  const TetMesh mesh = MakeRegularGridTetMesh({nx, ny, ny}, {0, 0, 0}, {10, 1, 1});
  SoftBody body(mesh, Material(FemMethod::kSmall, 1e5, 0.3), LumpedMassFromDensity(mesh, 1));
  std::vector<int> root, tip;
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    if (mesh.points[i].x() < 1e-9) root.push_back(static_cast<int>(i));
    if (mesh.points[i].x() > 10 - 1e-9) tip.push_back(static_cast<int>(i));
  }
  body.SetFixedNodes(root);
  body.SetPointForces(testing::TractionLoads(
      mesh, [](const Vec3& q) { return q.x() > 10 - 1e-9; }, Vec3(0, 0, -load)));
  SoftBodyState state = body.RestState();
  StaticNewtonSolver solver(body, {});
  EXPECT_EQ(solver.Solve(state).status, NewtonStatus::kConverged);
  double w = 0;
  for (int i : tip) w += (state.x[3 * i + 2] - mesh.points[i].z()) / tip.size();
  return -w;
}

TEST(Elasticity, CantileverBendingConvergesToBeamTheory) {
  // Timoshenko: delta = P L^3 / (3 E I) + P L / (kappa G A), kappa = 5/6, I = 1/12, A = 1.
  const double load = 1.0, young = 1e5, nu = 0.3, length = 10;
  const double shear = young / (2 * (1 + nu));
  const double beam =
      load * std::pow(length, 3) / (3 * young / 12.0) + load * length / (5.0 / 6.0 * shear);
  std::vector<double> errors, tips;
  for (int n : {1, 2, 4, 8}) {
    const double tip = CantileverTip(n, load);
    tips.push_back(tip);
    errors.push_back(std::abs(tip - beam) / beam);
    std::printf("cells across %d: tip %.6e, beam theory %.6e, relative error %.4f\n", n, tip, beam,
                errors.back());
  }
  // Linear tetrahedra are too stiff in bending (shear locking), so coarse meshes are far off;
  // the error must fall at every refinement, faster and faster as the asymptotic O(h^2)
  // regime is approached (observed ratios 1.7, 2.7, 3.1), the finest mesh (8 cells across,
  // 30720 tets) must be within 6 %, and the Richardson extrapolation of the last two levels
  // with the theoretical order 2 within 2.5 % of beam theory, which neglects the 3D clamping at
  // the root (slightly stiffer) and is itself only O((h/L)^2) accurate.
  for (size_t k = 1; k < errors.size(); ++k) {
    EXPECT_LT(errors[k], errors[k - 1]);
    EXPECT_GT(errors[k - 1] / errors[k], 1.6) << "level " << k;
  }
  EXPECT_LT(errors.back(), 0.06);
  const double extrapolated = tips[3] + (tips[3] - tips[2]) / 3;
  std::printf("Richardson (order 2): %.6e, relative error %.4f\n", extrapolated,
              (extrapolated - beam) / beam);
  EXPECT_NEAR(extrapolated, beam, 0.025 * beam);
}

TEST(Elasticity, CylinderPressedOnTable) {
  // Cylinder r = 0.5, height 1 on the plane z = 0, pushed down by 100 N at the top centre; the
  // top centre is held laterally (the finger), one top rim node in x (no spin about z).
  const TetMesh mesh = MakeCylinderGridTetMesh({7, 7, 9}, Vec3::Zero(), Vec3::UnitZ(), 0.5, 1);
  for (FemMethod method : {FemMethod::kSvd, FemMethod::kLarge}) {
    SoftBody body(mesh, Material(method, 1e4, 0.3), LumpedMassFromDensity(mesh, 100));
    const int top_centre = 3 + 7 * (3 + 7 * 8), rim = 3 + 7 * (6 + 7 * 8);
    ASSERT_TRUE(mesh.points[top_centre].isApprox(Vec3(0, 0, 1)));
    body.AddFixedDofs({3 * top_centre, 3 * top_centre + 1, 3 * rim});
    const double load = 100, k = 1e5;
    body.SetPointForces({{top_centre, Vec3(0, 0, -load)}});
    body.SetPlane(PenaltyPlane{Vec3::UnitZ(), 0.0, k});
    SoftBodyState state = body.RestState();
    StaticNewtonSolver solver(body, {});
    const NewtonReport r = solver.Solve(state);
    ASSERT_EQ(r.status, NewtonStatus::kConverged) << NewtonStatusName(r.status);
    Eigen::VectorXd f(body.num_dofs());
    body.ComputeForce(state.x, f);
    // Equilibrium: the table carries the whole load, with no friction.
    EXPECT_NEAR(body.contact_force().z(), load, 1e-6 * load);
    EXPECT_NEAR(body.contact_force().head<2>().norm(), 0, 1e-12);
    // Penetration: the depth of each node is its share of the load over k; the bottom face has
    // 49 nodes, so the mean depth is load / (49 k) and no node can exceed load / k.
    const PenaltyPlane plane{Vec3::UnitZ(), 0.0, k};
    const double depth = MaxPenetration(plane, state.x);
    EXPECT_GT(depth, load / (49 * k));
    EXPECT_LT(depth, 0.25 * load / k);
    for (int i = 0; i < body.num_nodes(); ++i) {
      if (mesh.points[i].z() > 0.2) {
        EXPECT_GT(state.x[3 * i + 2], 0);
      }
    }
    std::printf("%s: %d Newton iterations, max depth %.3e (load/k = %.1e), contact nodes %d\n",
                std::string(FemMethodName(method)).c_str(), r.iterations, depth, load / k,
                body.num_contacts());
  }
}

TEST(Elasticity, BlockRestingUnderGravity) {
  // Gravity on, no other load: the table force equals the weight; switched off, nothing.
  const TetMesh mesh = MakeRegularGridTetMesh({4, 4, 4}, {-0.5, -0.5, 0}, {0.5, 0.5, 1});
  const Eigen::VectorXd m = LumpedMassFromDensity(mesh, 500);
  SoftBody body(mesh, Material(FemMethod::kPolar, 1e5, 0.3), m);
  body.SetGravity(Vec3(0, 0, -9.81));
  body.SetPlane(PenaltyPlane{Vec3::UnitZ(), 0.0, 1e6});
  // Frictionless: hold x, y of two bottom corners so that the tangent is regular.
  body.AddFixedDofs({0, 1, 3 * 3 + 1});
  SoftBodyState state = body.RestState();
  StaticNewtonSolver solver(body, {});
  ASSERT_EQ(solver.Solve(state).status, NewtonStatus::kConverged);
  EXPECT_NEAR(m.sum(), 500.0, 1e-9);
  EXPECT_NEAR(body.contact_force().z(), 500 * 9.81, 1e-6 * 500 * 9.81);
  body.SetGravity(Vec3(0, 0, -9.81), false);
  EXPECT_EQ(body.ExternalLoad().norm(), 0);
}

}  // namespace
}  // namespace pliant::fem

namespace pliant::fem {
namespace {

TEST(Elasticity, LargeRotationBendingInOneLoadStep) {
  // Tip load with P L^2 / (E I) = 2 (tip rotation ~ 50 degrees) applied at once: the energy
  // line search must still converge, to the same equilibrium as 8 increments (conservative
  // load, hyperelastic model: path independent).
  const TetMesh mesh = MakeRegularGridTetMesh({21, 3, 3}, {0, 0, 0}, {10, 1, 1});
  const double young = 1e5, inertia = 1.0 / 12, load = 2 * young * inertia / 100;
  auto solve = [&](int increments, NewtonReport* last) {
    SoftBody body(mesh, Material(FemMethod::kPolar, young, 0.3), LumpedMassFromDensity(mesh, 1));
    std::vector<int> root;
    for (size_t i = 0; i < mesh.points.size(); ++i)
      if (mesh.points[i].x() < 1e-9) root.push_back(static_cast<int>(i));
    body.SetFixedNodes(root);
    SoftBodyState state = body.RestState();
    StaticNewtonOptions options;
    options.force_tolerance = 1e-10;
    options.displacement_tolerance = 1e-10;
    StaticNewtonSolver solver(body, options);
    for (int s = 1; s <= increments; ++s) {
      body.SetPointForces(testing::TractionLoads(
          mesh, [](const Vec3& q) { return q.x() > 10 - 1e-9; },
          Vec3(0, 0, -load * s / increments)));
      *last = solver.Solve(state);
      EXPECT_EQ(last->status, NewtonStatus::kConverged) << "increment " << s;
    }
    return state.x;
  };
  NewtonReport one, eight;
  const Eigen::VectorXd x1 = solve(1, &one), x8 = solve(8, &eight);
  // Large rotation indeed: the tip end moved by more than a third of the length.
  double tip_drop = 0;
  for (size_t i = 0; i < mesh.points.size(); ++i)
    tip_drop = std::max(tip_drop, mesh.points[i].z() - x8[3 * i + 2]);
  EXPECT_GT(tip_drop, 3.3);
  EXPECT_LT((x1 - x8).lpNorm<Eigen::Infinity>(), 1e-7);
  EXPECT_LE(one.iterations, 30);
  std::printf("one step: %d iterations, %d line-search cuts\n", one.iterations,
              one.line_search_cuts);
}

}  // namespace
}  // namespace pliant::fem

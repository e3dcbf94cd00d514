// Element-level verification of TetrahedronFem: patch tests, rotation invariance, tangents
// against finite differences, inverted elements, input errors.
#include "pliant/fem/tetrahedron_fem.h"

#include <gtest/gtest.h>

#include <tuple>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <unsupported/Eigen/MatrixFunctions>

#include "fem_test_util.h"
#include "pliant/core/error.h"
#include "pliant/fem/boundary_conditions.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

constexpr FemMethod kAll[] = {FemMethod::kSmall, FemMethod::kLarge, FemMethod::kPolar,
                              FemMethod::kSvd};

using testing::Material;

Eigen::VectorXd Map(const TetMesh& mesh, const Mat3& f, const Vec3& c) {
  Eigen::VectorXd x(3 * mesh.points.size());
  for (size_t i = 0; i < mesh.points.size(); ++i) x.segment<3>(3 * i) = f * mesh.points[i] + c;
  return x;
}

// Patch test: boundary nodes placed at x = F X + c, interior nodes free, solved to equilibrium
// by Newton from the rest positions; the interior must follow the same homogeneous map.
double PatchError(FemMethod method, const Mat3& f) {
  const TetMesh mesh = MakeRegularGridTetMesh({5, 4, 6}, {0, 0, 0}, {1, 0.8, 1.3});
  SoftBody body(mesh, Material(method), LumpedMassFromDensity(mesh, 1000));
  std::vector<int> boundary;
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    const Vec3& p = mesh.points[i];
    if (p.x() < 1e-9 || p.x() > 1 - 1e-9 || p.y() < 1e-9 || p.y() > 0.8 - 1e-9 || p.z() < 1e-9 ||
        p.z() > 1.3 - 1e-9)
      boundary.push_back(static_cast<int>(i));
  }
  body.SetFixedNodes(boundary);
  const Vec3 c(0.1, -0.2, 0.3);
  const Eigen::VectorXd target = Map(mesh, f, c);
  SoftBodyState state = body.RestState();
  for (int i : boundary) state.x.segment<3>(3 * i) = target.segment<3>(3 * i);
  StaticNewtonOptions options;
  options.force_tolerance = 1e-12;
  options.displacement_tolerance = 1e-13;
  StaticNewtonSolver solver(body, options);
  const NewtonReport report = solver.Solve(state);
  EXPECT_EQ(report.status, NewtonStatus::kConverged)
      << FemMethodName(method) << ": " << NewtonStatusName(report.status) << " after "
      << report.iterations << " iterations, residual " << report.residual << ", increment "
      << report.increment;
  return (state.x - target).lpNorm<Eigen::Infinity>();
}

TEST(TetrahedronFem, PatchTestSmallStrainAllMethods) {
  Mat3 a;
  a << 1.0, 0.3, -0.2, 0.1, -0.5, 0.4, 0.2, 0.25, 0.7;
  const Mat3 f = Mat3::Identity() + 1e-3 * a;  // general (non-symmetric) small gradient
  for (FemMethod m : {FemMethod::kSmall, FemMethod::kPolar, FemMethod::kSvd}) {
    EXPECT_LT(PatchError(m, f), 1e-12) << FemMethodName(m);
  }
  // The QR frame of `large` depends on each element's edges, so under a general homogeneous
  // strain its element rotations differ by O(strain): the patch test holds to O(strain^2).
  EXPECT_LT(PatchError(FemMethod::kLarge, f), 5e-6);
}

TEST(TetrahedronFem, PatchTestFiniteStrain) {
  // Finite homogeneous deformation with a 40 degree rotation: exact for polar and svd (same
  // F, hence same stress, in every element); for large exact under rotation + dilation only.
  const Mat3 q = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  Mat3 u;
  u << 1.15, 0.05, 0.02, 0.05, 0.9, -0.03, 0.02, -0.03, 1.05;
  for (FemMethod m : {FemMethod::kPolar, FemMethod::kSvd})
    EXPECT_LT(PatchError(m, q * u), 1e-11) << FemMethodName(m);
  EXPECT_LT(PatchError(FemMethod::kLarge, 1.1 * q), 1e-11);
}

TEST(TetrahedronFem, RotationInvariance) {
  const TetMesh mesh = MakeRegularGridTetMesh({3, 4, 3}, {0, 0, 0}, {1, 2, 1});
  const Mat3 q = Eigen::AngleAxisd(1.1, Vec3(0.3, -1, 0.5).normalized()).toRotationMatrix();
  const Eigen::VectorXd x = Map(mesh, q, Vec3(2, -1, 0.5));
  const double young = 1e5;  // force scale: E L^2 = 1e5 N
  for (FemMethod m : kAll) {
    TetrahedronFem fem(mesh, Material(m, young));
    TetFemData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, data, f);
    if (m == FemMethod::kSmall) {
      // Linear elasticity sees a rigid rotation as a large strain: spurious forces.
      EXPECT_GT(f.lpNorm<Eigen::Infinity>(), 1e-2 * young) << "small";
    } else {
      EXPECT_LT(f.lpNorm<Eigen::Infinity>(), 1e-9 * young) << FemMethodName(m);
      EXPECT_EQ(data.num_inverted, 0);
    }
  }
}

// Central finite differences of the force, column by column, against -K.
double TangentError(FemMethod method, TangentKind kind, const Eigen::VectorXd& x,
                    const TetMesh& mesh, double* scale) {
  TetrahedronFem fem(mesh, Material(method));
  TetFemData data = fem.MakeData();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
  fem.AddForce(x, data, f);
  BlockSparseMatrix k = BlockSparseMatrix::FromTetrahedra(fem.num_nodes(), mesh.tetrahedra);
  const auto slots = fem.ElementSlots(k);
  fem.AddStiffness(data, kind, 1.0, slots, k);
  const Eigen::MatrixXd dense = k.ToDense();
  Eigen::MatrixXd fd(x.size(), x.size());
  const double h = 1e-6;
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x, fp = Eigen::VectorXd::Zero(x.size()), fm = fp;
    xp[j] += h;
    xm[j] -= h;
    TetFemData d = fem.MakeData();
    fem.AddForce(xp, d, fp);
    fem.AddForce(xm, d, fm);
    fd.col(j) = -(fp - fm) / (2 * h);
  }
  *scale = dense.lpNorm<Eigen::Infinity>();
  return (dense - fd).lpNorm<Eigen::Infinity>() / *scale;
}

TEST(TetrahedronFem, TangentMatchesFiniteDifferences) {
  const TetMesh mesh = MakeRegularGridTetMesh({3, 3, 2}, {0, 0, 0}, {1, 1, 0.5});
  const Mat3 q = Eigen::AngleAxisd(0.8, Vec3(1, 1, 0).normalized()).toRotationMatrix();
  Mat3 u;
  u << 1.2, 0.1, 0.0, 0.1, 0.85, 0.05, 0.0, 0.05, 1.1;
  Eigen::VectorXd x = Map(mesh, q * u, Vec3::Zero());
  std::srand(3);
  x += 0.03 * Eigen::VectorXd::Random(x.size());  // inhomogeneous, finite strain
  double scale = 0;
  for (FemMethod m : {FemMethod::kSmall, FemMethod::kPolar, FemMethod::kSvd}) {
    EXPECT_LT(TangentError(m, TangentKind::kExact, x, mesh, &scale), 1e-6) << FemMethodName(m);
  }
  // The corotational tangent R K R^T drops dR: wrong by O(stress) away from rest ...
  EXPECT_GT(TangentError(FemMethod::kPolar, TangentKind::kCorotational, x, mesh, &scale), 1e-3);
  // ... and exact for a rigid motion, for every corotational method including large.
  const Eigen::VectorXd rigid = Map(mesh, q, Vec3(1, 2, 3));
  for (FemMethod m : {FemMethod::kLarge, FemMethod::kPolar, FemMethod::kSvd})
    EXPECT_LT(TangentError(m, TangentKind::kCorotational, rigid, mesh, &scale), 1e-6)
        << FemMethodName(m);
}

TEST(TetrahedronFem, ForceIsMinusEnergyGradient) {
  const TetMesh mesh = MakeRegularGridTetMesh({2, 2, 3}, {0, 0, 0}, {1, 1, 2});
  std::srand(5);
  const Eigen::VectorXd x =
      Map(mesh, Mat3::Identity(), Vec3::Zero()) + 0.1 * Eigen::VectorXd::Random(3 * 12);
  for (FemMethod m : {FemMethod::kSmall, FemMethod::kPolar, FemMethod::kSvd}) {
    TetrahedronFem fem(mesh, Material(m));
    TetFemData d = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, d, f);
    for (int j = 0; j < x.size(); j += 5) {
      Eigen::VectorXd xp = x, xm = x;
      xp[j] += 1e-6;
      xm[j] -= 1e-6;
      const double g = (fem.Energy(xp) - fem.Energy(xm)) / 2e-6;
      EXPECT_NEAR(-g, f[j], 1e-5 * f.lpNorm<Eigen::Infinity>()) << FemMethodName(m) << " " << j;
    }
  }
}

TEST(TetrahedronFem, MatrixFreeProductEqualsAssembled) {
  const TetMesh mesh = MakeRegularGridTetMesh({4, 3, 3}, {0, 0, 0}, {1.5, 1, 1});
  std::srand(7);
  const Eigen::VectorXd x =
      Map(mesh, Mat3::Identity(), Vec3::Zero()) + 0.05 * Eigen::VectorXd::Random(3 * 36);
  const Eigen::VectorXd dx = Eigen::VectorXd::Random(3 * 36);
  for (FemMethod m : kAll) {
    TetrahedronFem fem(mesh, Material(m));
    TetFemData d = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, d, f);
    BlockSparseMatrix k = BlockSparseMatrix::FromTetrahedra(fem.num_nodes(), mesh.tetrahedra);
    fem.AddStiffness(d, TangentKind::kCorotational, 2.0, fem.ElementSlots(k), k);
    Eigen::VectorXd y(x.size()), z = Eigen::VectorXd::Zero(x.size());
    k.Multiply(dx, y);
    fem.AddStiffnessProduct(d, 2.0, dx, z);
    EXPECT_LT((y - z).norm(), 1e-12 * y.norm()) << FemMethodName(m);
    EXPECT_LT((k.ToDense() * dx - y).norm(), 1e-12 * y.norm());
  }
}

TEST(TetrahedronFem, SetMaterialEqualsANewForceField) {
  // Forces, energy and both tangents after SetMaterial equal those of a force field built with
  // the new material, bit for bit, for every method and with per-element moduli; bad values
  // are refused and leave the old material in place.
  const TetMesh mesh = MakeRegularGridTetMesh({4, 3, 3}, {0, 0, 0}, {1.5, 1, 1});
  std::srand(3);
  const Eigen::VectorXd x =
      Map(mesh, Mat3::Identity(), Vec3::Zero()) + 0.05 * Eigen::VectorXd::Random(3 * 36);
  auto evaluate = [&](const TetrahedronFem& fem) {
    TetFemData d = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, d, f);
    BlockSparseMatrix k = BlockSparseMatrix::FromTetrahedra(fem.num_nodes(), mesh.tetrahedra);
    fem.AddStiffness(d, TangentKind::kCorotational, 1.0, fem.ElementSlots(k), k);
    const Eigen::MatrixXd corotational = k.ToDense();
    k.SetZero();
    fem.AddStiffness(d, TangentKind::kExact, 1.0, fem.ElementSlots(k), k);
    return std::make_tuple(f, d.energy, corotational, k.ToDense());
  };
  for (FemMethod m : kAll) {
    TetFemParameters after = Material(m, 3.7e4, 0.43);
    for (std::size_t e = 0; e < mesh.tetrahedra.size(); ++e)
      if (e % 3 == 0) after.element_young_modulus.push_back(1e4 + 100.0 * e);
    if (!after.element_young_modulus.empty())
      after.element_young_modulus.resize(mesh.tetrahedra.size(), 2e4);
    TetrahedronFem fem(mesh, Material(m, 1e5, 0.2));
    fem.SetMaterial(after);
    EXPECT_TRUE(evaluate(fem) == evaluate(TetrahedronFem(mesh, after))) << FemMethodName(m);
    const auto before_bad = evaluate(fem);
    EXPECT_THROW(fem.SetMaterial(Material(m, 1e5, 0.5)), core::InputError);
    EXPECT_THROW(fem.SetMaterial(Material(m, -1, 0.3)), core::InputError);
    TetFemParameters other = after;
    other.method = m == FemMethod::kLarge ? FemMethod::kPolar : FemMethod::kLarge;
    EXPECT_THROW(fem.SetMaterial(other), core::InputError);
    EXPECT_TRUE(evaluate(fem) == before_bad) << FemMethodName(m);
  }
}

TEST(TetrahedronFem, SvdRecoversInvertedElement) {
  TetMesh mesh;
  mesh.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  mesh.tetrahedra = {{0, 1, 2, 3}};
  SoftBody body(mesh, Material(FemMethod::kSvd), Eigen::Vector4d::Constant(1));
  body.SetFixedNodes({0, 1, 2});
  SoftBodyState state = body.RestState();
  state.x.segment<3>(9) = Vec3(0.1, 0.1, -0.5);  // pushed through the opposite face
  Eigen::VectorXd f(12);
  body.ComputeForce(state.x, f);
  EXPECT_EQ(body.fem_data().num_inverted, 1);
  EXPECT_GT(f[11], 0);  // pushes node 3 back up
  StaticNewtonSolver solver(body, {});
  const NewtonReport r = solver.Solve(state);
  EXPECT_EQ(r.status, NewtonStatus::kConverged) << NewtonStatusName(r.status);
  EXPECT_EQ(r.inverted_elements, 0);
  EXPECT_LT((state.x.segment<3>(9) - Vec3(0, 0, 1)).norm(), 1e-8);
}

TEST(TetrahedronFem, RejectsBadInput) {
  TetMesh mesh;
  mesh.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 0)};
  mesh.tetrahedra = {{0, 1, 2, 3}, {0, 1, 4, 2}};  // the second is flat (z = 0)
  try {
    TetrahedronFem fem(mesh, Material(FemMethod::kLarge));
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tetrahedron 1 (nodes 0 1 4 2) is degenerate"),
              std::string::npos)
        << e.what();
  }
  mesh.tetrahedra = {{0, 2, 1, 3}};
  EXPECT_THROW(TetrahedronFem(mesh, Material(FemMethod::kLarge)), core::InputError);
  mesh.tetrahedra = {{0, 1, 2, 3}};
  try {
    TetrahedronFem fem(mesh, Material(FemMethod::kLarge, 1e5, 0.5));
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("poissonRatio = 0.5 must be in (-1, 0.5)"),
              std::string::npos)
        << e.what();
  }
  TetFemParameters p = Material(FemMethod::kLarge);
  p.element_young_modulus = {1, 2};
  EXPECT_THROW(TetrahedronFem(mesh, p), core::InputError);
  EXPECT_THROW(ParseFemMethod("corotational"), core::InputError);
  EXPECT_EQ(ParseFemMethod("svd"), FemMethod::kSvd);
}

TEST(TetrahedronFem, PerElementYoungModulus) {
  // Two stacked cubes in series under a tensile load: the softer half stretches E1/E2 times
  // more. Element E taken from the z position of the element.
  const TetMesh mesh = MakeRegularGridTetMesh({3, 3, 5}, {0, 0, 0}, {1, 1, 2});
  TetFemParameters p = Material(FemMethod::kSmall, 1e5, 0.0);
  for (const Tetra& t : mesh.tetrahedra) {
    double zc = 0;
    for (int a : t) zc += mesh.points[a].z() / 4;
    p.element_young_modulus.push_back(zc < 1 ? 1e5 : 4e5);
  }
  SoftBody body(mesh, p, LumpedMassFromDensity(mesh, 1));
  std::vector<int> bottom, top;
  for (size_t i = 0; i < mesh.points.size(); ++i) {
    if (mesh.points[i].z() < 1e-9) bottom.push_back(static_cast<int>(i));
    if (mesh.points[i].z() > 2 - 1e-9) top.push_back(static_cast<int>(i));
  }
  body.SetFixedNodes(bottom);
  // nu = 0 and a uniform traction of 1000 Pa on the top face (1 m^2): uniaxial stress.
  body.SetPointForces(testing::TractionLoads(
      mesh, [](const Vec3& q) { return q.z() > 2 - 1e-9; }, Vec3(0, 0, 1000)));
  SoftBodyState state = body.RestState();
  StaticNewtonSolver solver(body, {});
  ASSERT_EQ(solver.Solve(state).status, NewtonStatus::kConverged);
  const int mid = 4 + 9 * 2;  // a node at z = 1
  const double u_mid = state.x[3 * mid + 2] - 1, u_top = state.x[3 * top[0] + 2] - 2;
  EXPECT_NEAR(u_mid, 1000.0 / 1e5, 1e-12);
  EXPECT_NEAR(u_top - u_mid, 1000.0 / 4e5, 1e-12);
}

}  // namespace
}  // namespace pliant::fem

namespace pliant::fem {
namespace {
TEST(TetrahedronFem, PolarRotationWarmMatchesSvd) {
  std::srand(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Mat3 q =
        Eigen::AngleAxisd(3.0 * trial / 50, Vec3::Random().normalized()).toRotationMatrix();
    const Mat3 u = Mat3::Identity() + 0.3 * Mat3::Random();
    const Mat3 f = q * (u * u.transpose()).sqrt();  // SPD stretch
    const Mat3 exact = InvertibleRotation(f, nullptr);
    EXPECT_LT((PolarRotation(f) - exact).norm(), 1e-12);
    const Mat3 guess =
        exact * Eigen::AngleAxisd(0.1, Vec3::Random().normalized()).toRotationMatrix();
    EXPECT_LT((PolarRotationWarm(f, guess) - exact).norm(), 1e-12);
    EXPECT_LT((PolarRotationWarm(f, Mat3::Identity()) - exact).norm(), 1e-12);
  }
}
}  // namespace
}  // namespace pliant::fem

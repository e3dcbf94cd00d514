// St Venant-Kirchhoff tetrahedra (linear and quadratic): a homogeneous finite strain against the
// closed form (energy, the traction on a face, no force inside), forces against the energy and
// tangents against the forces by finite differences at a large random deformation, the small-
// strain limit equal to the corotated material, rotations that cost nothing, the uniaxial
// nominal stress against E (l^2 - 1) l / 2 through the whole engine path (SoftBody and Newton),
// bad input. The comparison with CalculiX's C3D4 / C3D10 under NLGEOM (the same material) is in
// calculix_quadratic_test.cc.
#include "pliant/fem/hyperelastic_tetrahedron_fem.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "fem_test_util.h"
#include "mesh_test_util.h"
#include "pliant/core/error.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/mesh_refine.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

using testing::MakeBoxTetMesh;

constexpr double kE = 1e5, kNu = 0.3;

TetFemParameters Svk(double young = kE, double nu = kNu) {
  TetFemParameters p = testing::Material(FemMethod::kPolar, young, nu);
  p.law = MaterialLaw::kStVenantKirchhoff;
  return p;
}

Eigen::VectorXd Flatten(const std::vector<Vec3>& points) {
  Eigen::VectorXd x(3 * points.size());
  for (size_t i = 0; i < points.size(); ++i) x.segment<3>(3 * i) = points[i];
  return x;
}

// Both orders of the same box.
std::vector<TetMesh> Meshes(int nx, int ny, int nz, const Vec3& size) {
  const TetMesh linear = MakeBoxTetMesh(nx, ny, nz, size);
  return {linear, QuadraticTetMesh(linear)};
}

// x = F X + c for a given F: the energy is V psi(F), no force on an interior node, and the
// nodal forces are those of the nominal stress P = F S.
TEST(HyperelasticTetFem, HomogeneousFiniteStrainMatchesTheClosedForm) {
  Mat3 F;
  F << 1.2, 0.1, -0.05, 0.02, 0.85, 0.07, -0.04, 0.03, 1.1;  // strains of 10-20 %
  const auto [lambda, mu] = LameCoefficients(kE, kNu);
  const Mat3 E = 0.5 * (F.transpose() * F - Mat3::Identity());
  const Mat3 S = lambda * E.trace() * Mat3::Identity() + 2 * mu * E;
  const Mat3 P = F * S;
  const double psi = mu * E.squaredNorm() + 0.5 * lambda * E.trace() * E.trace();
  const double side = 0.3;
  for (const TetMesh& mesh : Meshes(3, 3, 3, Vec3(side, side, side))) {
    const HyperelasticTetFem fem(mesh, Svk());
    EXPECT_EQ(fem.nodes_per_element(), mesh.quadratic() ? 10 : 4);
    Eigen::VectorXd x(3 * mesh.points.size());
    for (size_t i = 0; i < mesh.points.size(); ++i)
      x.segment<3>(3 * i) = F * mesh.points[i] + Vec3(0.1, -0.2, 0.3);
    HyperelasticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, data, f);
    const double volume = side * side * side;
    EXPECT_NEAR(data.energy, volume * psi, 1e-12 * volume * psi) << mesh.quadratic();
    const double fmax = f.lpNorm<Eigen::Infinity>();
    for (size_t i = 0; i < mesh.points.size(); ++i) {
      const Vec3& X = mesh.points[i];
      if ((X.array() > 1e-9).all() && (X.array() < side - 1e-9).all())
        EXPECT_LT(f.segment<3>(3 * i).norm(), 1e-10 * fmax) << "interior node " << i;
    }
    // The forces balance, and their virtual work in any affine mode dF is -V P : dF: the
    // discrete nominal stress is P.
    EXPECT_LT(std::abs(f.sum()), 1e-10 * fmax * f.size());
    Mat3 dF;
    dF << 0.3, -0.2, 0.1, 0.05, 0.4, -0.3, 0.2, 0.1, -0.1;
    double work = 0;
    for (size_t i = 0; i < mesh.points.size(); ++i)
      work += f.segment<3>(3 * i).dot(dF * mesh.points[i]);
    EXPECT_NEAR(work, -volume * (P.array() * dF.array()).sum(),
                1e-10 * volume * P.norm() * dF.norm());
  }
}

struct Deformed {
  TetMesh mesh;
  Eigen::VectorXd x;
};

// A large, non-affine deformation: a bend and a twist of 10-25 % strain plus noise, with a
// curved edge in the quadratic mesh.
Deformed MakeDeformed(bool quadratic) {
  Deformed d;
  const TetMesh linear = MakeBoxTetMesh(2, 1, 1, Vec3(0.2, 0.1, 0.1));
  d.mesh = quadratic ? QuadraticTetMesh(linear) : linear;
  if (quadratic) d.mesh.points[d.mesh.edge_nodes[0][0]] += Vec3(0.002, -0.003, 0.001);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  d.x = Flatten(d.mesh.points);
  for (size_t i = 0; i < d.mesh.points.size(); ++i) {
    const Vec3& X = d.mesh.points[i];
    const Eigen::AngleAxisd twist(2.0 * X.x(), Vec3::UnitX());
    d.x.segment<3>(3 * i) = twist * Vec3(1.15 * X.x(), 0.9 * X.y(), X.z() + 0.5 * X.x() * X.x());
    for (int a = 0; a < 3; ++a) d.x[3 * i + a] += 0.003 * u(rng);
  }
  return d;
}

// K at x, dense, of the given kind (the force pass first, as a solver calls it).
Eigen::MatrixXd DenseTangent(const HyperelasticTetFem& fem, const Eigen::VectorXd& x,
                             TangentKind kind) {
  BlockSparseMatrix k = fem.MakePattern();
  const std::vector<int> slots = fem.ElementSlots(k);
  HyperelasticTetData data = fem.MakeData();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
  fem.AddForce(x, data, f);
  k.SetZero();
  fem.AddStiffness(data, kind, 1.0, slots, k);
  return k.ToDense();
}

TEST(HyperelasticTetFem, ForceIsMinusEnergyGradient) {
  for (bool quadratic : {false, true}) {
    const Deformed d = MakeDeformed(quadratic);
    const HyperelasticTetFem fem(d.mesh, Svk());
    HyperelasticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(d.x.size());
    fem.AddForce(d.x, data, f);
    EXPECT_EQ(data.num_inverted, 0);
    const double h = 1e-7;
    double worst = 0;
    for (Eigen::Index i = 0; i < d.x.size(); ++i) {
      Eigen::VectorXd xp = d.x, xm = d.x;
      xp[i] += h;
      xm[i] -= h;
      worst = std::max(worst, std::abs((fem.Energy(xp) - fem.Energy(xm)) / (2 * h) + f[i]));
    }
    EXPECT_LT(worst, 1e-6 * f.lpNorm<Eigen::Infinity>()) << quadratic;
  }
}

TEST(HyperelasticTetFem, TangentMatchesFiniteDifferencesAndIsSymmetric) {
  for (bool quadratic : {false, true}) {
    const Deformed d = MakeDeformed(quadratic);
    const HyperelasticTetFem fem(d.mesh, Svk());
    const Eigen::MatrixXd exact = DenseTangent(fem, d.x, TangentKind::kExact);
    HyperelasticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(d.x.size());
    fem.AddForce(d.x, data, f);
    const double h = 1e-7;
    Eigen::MatrixXd fd(d.x.size(), d.x.size());
    for (Eigen::Index j = 0; j < d.x.size(); ++j) {
      Eigen::VectorXd xp = d.x, xm = d.x, fp = Eigen::VectorXd::Zero(d.x.size()), fm = fp;
      xp[j] += h;
      xm[j] -= h;
      HyperelasticTetData scratch = data;
      fem.AddForce(xp, scratch, fp);
      fem.AddForce(xm, scratch, fm);
      fd.col(j) = -(fp - fm) / (2 * h);
    }
    const double scale = fd.lpNorm<Eigen::Infinity>();
    EXPECT_LT((exact - fd).lpNorm<Eigen::Infinity>(), 1e-5 * scale) << quadratic;
    EXPECT_LT((fd - fd.transpose()).lpNorm<Eigen::Infinity>(), 1e-5 * scale) << quadratic;
    // The fused pass gives the same force and twice the matrix at scale 2.
    BlockSparseMatrix k2 = fem.MakePattern();
    const std::vector<int> slots = fem.ElementSlots(k2);
    k2.SetZero();
    Eigen::VectorXd f2 = Eigen::VectorXd::Zero(d.x.size());
    HyperelasticTetData d2 = fem.MakeData();
    fem.AddForceAndStiffness(d.x, d2, f2, 2.0, slots, k2);
    EXPECT_LT((k2.ToDense() - 2 * exact).lpNorm<Eigen::Infinity>(), 1e-12 * scale);
    EXPECT_LT((f2 - f).lpNorm<Eigen::Infinity>(), 1e-12 * f.lpNorm<Eigen::Infinity>());
  }
}

// At rest the tangent is the small-strain stiffness, the corotated material's; a rotated
// undeformed body has no energy and no force.
TEST(HyperelasticTetFem, SmallStrainLimitIsTheCorotatedMaterialAndRotationsAreFree) {
  for (bool quadratic : {false, true}) {
    const Deformed d = MakeDeformed(quadratic);
    const HyperelasticTetFem fem(d.mesh, Svk());
    const Eigen::VectorXd rest = Flatten(d.mesh.points);
    const Eigen::MatrixXd svk = DenseTangent(fem, rest, TangentKind::kExact);
    // The corotated body's tangent on the same mesh and pattern.
    SoftBody body(d.mesh, testing::Material(FemMethod::kPolar, kE, kNu),
                  LumpedMassFromDensity(d.mesh, 1000));
    BlockSparseMatrix a = body.MakeMatrix();
    Eigen::VectorXd fc = Eigen::VectorXd::Zero(rest.size());
    body.ComputeForceAndStiffness(rest, fc, 1.0, a);
    const Eigen::MatrixXd corot = a.ToDense();
    EXPECT_LT((svk - corot).lpNorm<Eigen::Infinity>(), 1e-9 * corot.lpNorm<Eigen::Infinity>());
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(1.3, Vec3(0.2, -0.5, 0.8).normalized()).toRotationMatrix();
    Eigen::VectorXd x(rest.size());
    for (size_t i = 0; i < d.mesh.points.size(); ++i)
      x.segment<3>(3 * i) = r * d.mesh.points[i] + Vec3(1, 2, 3);
    HyperelasticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, data, f);
    EXPECT_LT(data.energy, 1e-20);
    // Against the force of a 1e-9 strain, K times 1e-9 of the box's 0.2 m.
    EXPECT_LT(f.lpNorm<Eigen::Infinity>(), 1e-9 * 0.2 * corot.lpNorm<Eigen::Infinity>());
  }
}

// Under strong compression (stretch 0.6 along x) the exact tangent is indefinite; the projected
// one (kCorotational) is positive semidefinite there and equal to the exact one at rest.
TEST(HyperelasticTetFem, ProjectedTangentIsPositiveSemidefiniteAndExactAtRest) {
  for (bool quadratic : {false, true}) {
    const Deformed d = MakeDeformed(quadratic);
    const HyperelasticTetFem fem(d.mesh, Svk());
    const Eigen::VectorXd rest = Flatten(d.mesh.points);
    const Eigen::MatrixXd at_rest = DenseTangent(fem, rest, TangentKind::kExact);
    const Eigen::MatrixXd projected_at_rest = DenseTangent(fem, rest, TangentKind::kCorotational);
    EXPECT_LT((projected_at_rest - at_rest).lpNorm<Eigen::Infinity>(),
              1e-9 * at_rest.lpNorm<Eigen::Infinity>());
    Eigen::VectorXd squeezed = rest;
    for (Eigen::Index i = 0; i < rest.size(); i += 3) squeezed[i] *= 0.6;
    const double scale = at_rest.lpNorm<Eigen::Infinity>();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> exact(
        DenseTangent(fem, squeezed, TangentKind::kExact));
    EXPECT_LT(exact.eigenvalues().minCoeff(), -1e-3 * scale) << quadratic;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> projected(
        DenseTangent(fem, squeezed, TangentKind::kCorotational));
    EXPECT_GT(projected.eigenvalues().minCoeff(), -1e-10 * scale) << quadratic;
  }
}

// A block in uniaxial stress through the engine path (SoftBody, StaticNewtonSolver): the end face
// at x = 0 on rollers (x fixed, one node pinned), a total force N on the end face x = L spread
// as consistent nodal loads. With nu = 0 the lateral stretch stays 1 and the nominal stress is
// P_11 = E (l^2 - 1) l / 2: every node must sit at the root l of that cubic, in tension and in
// compression, which differs from linear elasticity's l - 1 = P_11 / E by more than 5 %.
TEST(HyperelasticTetFem, UniaxialStretchFollowsTheStVenantKirchhoffCubic) {
  // A short block: a slender bar would buckle (a negative tangent) before the compressed
  // state is reached, as the law's geometric stiffness says it must.
  const double length = 0.05, side = 0.05;
  for (const TetMesh& mesh : Meshes(2, 2, 2, Vec3(length, side, side))) {
    for (double nominal : {0.12 * kE, -0.08 * kE}) {
      SoftBody body(mesh, Svk(kE, 0.0), LumpedMassFromDensity(mesh, 1000));
      std::vector<int> dofs;
      for (size_t i = 0; i < mesh.points.size(); ++i) {
        const Vec3& X = mesh.points[i];
        if (X.x() < 1e-12) {
          dofs.push_back(3 * static_cast<int>(i));
          if (X.y() < 1e-12) dofs.push_back(3 * static_cast<int>(i) + 1);
          if (X.z() < 1e-12) dofs.push_back(3 * static_cast<int>(i) + 2);
        }
      }
      body.AddFixedDofs(dofs);
      body.SetPointForces(testing::TractionLoads(
          mesh, [&](const Vec3& X) { return X.x() > length - 1e-12; }, Vec3(nominal, 0, 0)));
      SoftBodyState s = body.RestState();
      StaticNewtonOptions o;
      o.force_tolerance = 1e-10;
      StaticNewtonSolver newton(body, o);
      const NewtonReport r = newton.Solve(s);
      ASSERT_EQ(r.status, NewtonStatus::kConverged)
          << NewtonStatusName(r.status) << " quadratic " << mesh.quadratic() << " P " << nominal
          << " iterations " << r.iterations << " fallbacks " << r.tangent_fallbacks;
      // Root of E (l^2 - 1) l / 2 = nominal by Newton from the linear guess.
      double l = 1 + nominal / kE;
      for (int it = 0; it < 50; ++it)
        l -= (0.5 * kE * (l * l - 1) * l - nominal) / (0.5 * kE * (3 * l * l - 1));
      for (size_t i = 0; i < mesh.points.size(); ++i) {
        const Vec3& X = mesh.points[i];
        const Vec3 u = s.x.segment<3>(3 * i) - X;
        EXPECT_NEAR(u.x(), (l - 1) * X.x(), 1e-9 * length) << i;
        EXPECT_NEAR(u.y(), 0, 1e-9 * length) << i;
        EXPECT_NEAR(u.z(), 0, 1e-9 * length) << i;
      }
      // The law differs from linear elasticity by more than the tolerance above.
      EXPECT_GT(std::abs((l - 1) - nominal / kE), 0.05 * std::abs(nominal / kE));
    }
  }
}

TEST(HyperelasticTetFem, RejectsBadInput) {
  TetMesh one;
  one.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  one.tetrahedra = {{0, 1, 2, 3}};
  EXPECT_THROW(HyperelasticTetFem(one, testing::Material(FemMethod::kPolar)), core::InputError);
  EXPECT_THROW(HyperelasticTetFem(one, Svk(kE, 0.5)), core::InputError);
  EXPECT_THROW(HyperelasticTetFem(one, Svk(-1.0, 0.3)), core::InputError);
  TetMesh flipped = one;
  std::swap(flipped.tetrahedra[0][1], flipped.tetrahedra[0][2]);
  const std::string inverted = testing::InputErrorOf([&] { HyperelasticTetFem bad(flipped, Svk()); });
  EXPECT_NE(inverted.find("tetrahedron 0"), std::string::npos) << inverted;
  EXPECT_NE(inverted.find("inverted"), std::string::npos) << inverted;
  TetMesh out_of_range = one;
  out_of_range.tetrahedra[0][3] = 9;
  EXPECT_THROW(HyperelasticTetFem(out_of_range, Svk()), core::InputError);
  TetMesh folded = QuadraticTetMesh(one);
  folded.points[folded.edge_nodes[0][0]] = Vec3(2, 0, 0);
  const std::string fold = testing::InputErrorOf([&] { HyperelasticTetFem bad(folded, Svk()); });
  EXPECT_NE(fold.find("quadrature point"), std::string::npos) << fold;
  HyperelasticTetFem fem(one, Svk());
  TetFemParameters corotated = Svk();
  corotated.law = MaterialLaw::kCorotated;
  EXPECT_THROW(fem.SetMaterial(corotated), core::InputError);
}

}  // namespace
}  // namespace pliant::fem

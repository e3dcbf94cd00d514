// Pliant's quadratic tetrahedra against CalculiX's C3D10 on the same mesh, the same corner
// loads and the same clamp: the same element, so the same discrete answer. Linear elasticity
// (`small`, no NLGEOM) must agree to CalculiX's printed precision, at nu = 0.45 where linear
// tetrahedra lock; geometric nonlinearity (`polar` against NLGEOM) to within the difference of
// the two materials (corotated linear and St Venant-Kirchhoff, O(strain^2)); the St Venant-
// Kirchhoff law against NLGEOM, the same material, to CalculiX's convergence tolerance, with
// quadratic elements against C3D10 and linear ones against C3D4.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>

#include "calculix.h"
#include "fem_test_util.h"
#include "mesh_test_util.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/mesh_refine.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

constexpr double kL = 0.3, kH = 0.05, kE = 2e4;

struct Case {
  TetMesh base, quadratic;
  std::vector<std::pair<int, Vec3>> loads;  // on corner nodes of the end face
};

Case MakeCase(double load) {
  Case c;
  c.base = testing::MakeBoxTetMesh(6, 1, 2, Vec3(kL, kH, kH));
  c.quadratic = QuadraticTetMesh(c.base);
  std::vector<int> tip;
  for (size_t i = 0; i < c.base.points.size(); ++i)
    if (c.base.points[i].x() > kL - 1e-12) tip.push_back(static_cast<int>(i));
  for (int i : tip) c.loads.push_back({i, Vec3(0, 0, -load / tip.size())});
  return c;
}

calculix::Result RunCcx(const Case& c, double nu, bool nlgeom, const std::string& name,
                        calculix::Element element = calculix::Element::kC3D10) {
  calculix::Problem p;
  p.mesh = c.base;
  p.element = element;
  p.young_modulus = kE;
  p.poisson_ratio = nu;
  for (size_t i = 0; i < c.base.points.size(); ++i)
    if (c.base.points[i].x() < 1e-12) p.fixed_points.push_back(static_cast<int>(i));
  p.point_forces = c.loads;
  p.nlgeom = nlgeom;
  return calculix::RunCalculix(p, testing::ScratchDir("ccx_quadratic_" + name));
}

// Displacements of every node of the quadratic mesh (corners, then mid-edge nodes), or of the
// linear one.
std::vector<Vec3> RunPliant(const Case& c, double nu, FemMethod method, int steps,
                            MaterialLaw law = MaterialLaw::kCorotated, bool quadratic = true) {
  const TetMesh& mesh = quadratic ? c.quadratic : c.base;
  TetFemParameters material = testing::Material(method, kE, nu);
  material.law = law;
  SoftBody body(mesh, material, LumpedMassFromDensity(mesh, 1000));
  std::vector<int> clamp;
  for (size_t i = 0; i < mesh.points.size(); ++i)
    if (mesh.points[i].x() < 1e-12) clamp.push_back(static_cast<int>(i));
  body.SetFixedNodes(clamp);
  SoftBodyState s = body.RestState();
  StaticNewtonOptions o;
  o.force_tolerance = 1e-9;  // the residual's round-off floor here is ~5e-11
  o.displacement_tolerance = 1e-11;
  StaticNewtonSolver newton(body, o);
  for (int k = 1; k <= steps; ++k) {
    std::vector<PointForce> f;
    for (const auto& [node, force] : c.loads) f.push_back({node, force * k / steps});
    body.SetPointForces(f);
    const NewtonReport r = newton.Solve(s);
    EXPECT_EQ(r.status, NewtonStatus::kConverged)
        << "step " << k << ": " << NewtonStatusName(r.status) << " after " << r.iterations
        << " iterations, residual " << r.residual << ", increment " << r.increment;
  }
  std::vector<Vec3> u(mesh.points.size());
  for (size_t i = 0; i < u.size(); ++i) u[i] = s.x.segment<3>(3 * i) - mesh.points[i];
  return u;
}

struct Compared {
  double corner = 0, mid = 0, scale = 0;  // max |du| over corners, over mid-edge nodes; max |u|
};

Compared Compare(const Case& c, const calculix::Result& ccx, const std::vector<Vec3>& u) {
  const auto mid = testing::MidEdgeNodeMap(c.quadratic);
  Compared out;
  for (size_t i = 0; i < c.base.points.size(); ++i) {
    out.corner = std::max(out.corner, (u[i] - ccx.displacements[i]).norm());
    out.scale = std::max(out.scale, ccx.displacements[i].norm());
  }
  const std::vector<std::array<int, 2>> edges = calculix::MidEdges(c.base);
  EXPECT_EQ(edges.size(), c.quadratic.points.size() - c.base.points.size());
  for (size_t k = 0; k < edges.size(); ++k)
    out.mid = std::max(out.mid, (u[mid.at({edges[k][0], edges[k][1]})] -
                                 ccx.mid_edge_displacements[k]).norm());
  return out;
}

TEST(CalculixQuadratic, LinearElasticityMatchesC3D10NearIncompressibility) {
  if (!calculix::CalculixAvailable()) GTEST_SKIP() << "ccx (calculix-ccx) missing";
  const Case c = MakeCase(0.5);
  for (double nu : {0.3, 0.45}) {
    const calculix::Result ccx = RunCcx(c, nu, false, "linear_" + std::to_string(nu));
    const Compared d = Compare(c, ccx, RunPliant(c, nu, FemMethod::kSmall, 1));
    std::printf("nu %.2f: max |u| %.4e m; max |du| corners %.2e, mid-edge %.2e m\n", nu, d.scale,
                d.corner, d.mid);
    // CalculiX prints 7 significant digits (1e-7 relative) and solves with SPOOLES.
    EXPECT_LT(d.corner, 1e-6 * d.scale) << nu;
    EXPECT_LT(d.mid, 1e-6 * d.scale) << nu;
  }
}

TEST(CalculixQuadratic, FiniteDeflectionMatchesC3D10Nlgeom) {
  if (!calculix::CalculixAvailable()) GTEST_SKIP() << "ccx (calculix-ccx) missing";
  const Case c = MakeCase(0.06);
  const calculix::Result ccx = RunCcx(c, 0.4, true, "nlgeom");
  ASSERT_NEAR(ccx.final_time, 1.0, 1e-9);
  const Compared d = Compare(c, ccx, RunPliant(c, 0.4, FemMethod::kPolar, 4));
  std::printf("NLGEOM: max |u| %.4e m (%.0f %% of L); max |du| corners %.2e, mid-edge %.2e m\n",
              d.scale, 100 * d.scale / kL, d.corner, d.mid);
  EXPECT_GT(d.scale, 0.1 * kL) << "the test must reach a finite deflection";
  // Measured 0.17 % (corners and mid-edge nodes alike).
  EXPECT_LT(d.corner, 0.01 * d.scale);
  EXPECT_LT(d.mid, 0.01 * d.scale);
}

TEST(CalculixQuadratic, StVenantKirchhoffMatchesNlgeomOnBothElementOrders) {
  if (!calculix::CalculixAvailable()) GTEST_SKIP() << "ccx (calculix-ccx) missing";
  const Case c = MakeCase(0.06);
  const calculix::Result c3d10 = RunCcx(c, 0.4, true, "svk10");
  ASSERT_NEAR(c3d10.final_time, 1.0, 1e-9);
  const Compared d = Compare(c, c3d10, RunPliant(c, 0.4, FemMethod::kPolar, 4,
                                                  MaterialLaw::kStVenantKirchhoff));
  std::printf("C3D10 NLGEOM: max |u| %.4e m; St Venant-Kirchhoff max |du| corners %.2e, mid-edge "
              "%.2e m\n",
              d.scale, d.corner, d.mid);
  EXPECT_GT(d.scale, 0.1 * kL);
  // Measured 1.1e-7 of max |u|, CalculiX's printed precision (the polar corotated law above
  // differs by 1.7e-3).
  EXPECT_LT(d.corner, 1e-6 * d.scale);
  EXPECT_LT(d.mid, 1e-6 * d.scale);
  const calculix::Result c3d4 = RunCcx(c, 0.4, true, "svk4", calculix::Element::kC3D4);
  ASSERT_NEAR(c3d4.final_time, 1.0, 1e-9);
  const std::vector<Vec3> u = RunPliant(c, 0.4, FemMethod::kPolar, 4,
                                        MaterialLaw::kStVenantKirchhoff, /*quadratic=*/false);
  double worst = 0, scale = 0;
  for (size_t i = 0; i < c.base.points.size(); ++i) {
    worst = std::max(worst, (u[i] - c3d4.displacements[i]).norm());
    scale = std::max(scale, c3d4.displacements[i].norm());
  }
  std::printf("C3D4 NLGEOM: max |u| %.4e m; St Venant-Kirchhoff max |du| %.2e m\n", scale, worst);
  EXPECT_GT(scale, 0.02 * kL) << "linear tetrahedra lock, yet must bend visibly";
  EXPECT_LT(worst, 1e-6 * scale);  // measured 2.8e-7
}

}  // namespace
}  // namespace pliant::fem

// Large rotation: a cantilever deflected to large rotation by Pliant's quasi-static
// Newton solver (TetrahedronFem, corotational), compared with CalculiX 2.20 with geometric
// nonlinearity (NLGEOM) on the same geometry. Tolerances are justified in docs/meshes.md.
//
// Two comparisons:
//  1. Same mesh, same nodal loads, CalculiX C3D4: both codes use the same linear tetrahedra,
//     so the difference is the formulation only (corotated linear elasticity vs CalculiX's
//     St. Venant-Kirchhoff, total Lagrangian), which for bending differs at O(strain^2).
//  2. Different elements: CalculiX C3D10 (converged, within 0.2 % of the elastica, see
//     calculix_harness_test) vs Pliant's linear tetrahedra, which lock in bending. Locking acts
//     as a stiffer beam (EI_eff = EI / c) also when the beam is rotated, since the corotational
//     element sees the unrotated deformation; so Pliant under c P must deflect as C3D10 under P,
//     with c measured from the two codes' small-load (linear) deflections.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "calculix.h"
#include "mesh_test_util.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

using calculix::BoundaryTrianglesOnPlane;
using calculix::PointsOnPlane;

// Beam [0, L] x [0, b] x [0, h] clamped at x = 0, dead load P in -z spread over the end face.
constexpr double kL = 1.0, kB = 0.05, kH = 0.05, kE = 1e7, kNu = 0.3;
constexpr double kI = kB * kH * kH * kH / 12.0;
// Load parameter P L^2 / (E I) = 4: the tip rotates by 64 degrees (C3D10, NLGEOM).
constexpr double kAlpha = 4.0;
constexpr double kP = kAlpha * kE * kI / (kL * kL);

struct Tip {
  Vec3 u = Vec3::Zero();  // mean displacement of the end-face nodes (m)
  double rotation = 0;    // rotation of the end face's edge (L, 0, 0)-(L, 0, h) (rad)
};

Tip MeasureTip(const TetMesh& mesh, const std::vector<Vec3>& u) {
  Tip tip;
  const std::vector<int> face = PointsOnPlane(mesh, 0, kL);
  for (int v : face) tip.u += u[v] / face.size();
  int bottom = -1, top = -1;
  for (int v : face) {
    if ((mesh.points[v] - Vec3(kL, 0, 0)).norm() < 1e-9) bottom = v;
    if ((mesh.points[v] - Vec3(kL, 0, kH)).norm() < 1e-9) top = v;
  }
  EXPECT_GE(bottom, 0);
  EXPECT_GE(top, 0);
  const Vec3 d = (mesh.points[top] + u[top]) - (mesh.points[bottom] + u[bottom]);
  tip.rotation = std::acos(d.normalized().z());
  return tip;
}

// Consistent nodal loads of a uniform traction on the end face, for linear triangles.
std::vector<PointForce> EndLoads(const TetMesh& mesh, double total) {
  std::map<int, Vec3> f;
  const Vec3 traction(0, 0, -total / (kB * kH));
  for (const Triangle& t : BoundaryTrianglesOnPlane(mesh, 0, kL)) {
    const double area =
        0.5 *
        (mesh.points[t[1]] - mesh.points[t[0]]).cross(mesh.points[t[2]] - mesh.points[t[0]]).norm();
    for (int v : t) {
      auto [it, inserted] = f.try_emplace(v, Vec3::Zero());
      it->second += area / 3.0 * traction;
    }
  }
  std::vector<PointForce> out;
  for (const auto& [v, force] : f) out.push_back({v, force});
  return out;
}

// Pliant: quasi-static Newton with the load applied in `steps` equal increments (each solve
// starts from the previous equilibrium, as CalculiX's increments do).
std::vector<Vec3> SolvePliant(const TetMesh& mesh, FemMethod method, double load, int steps) {
  TetFemParameters material;
  material.young_modulus = kE;
  material.poisson_ratio = kNu;
  material.method = method;
  SoftBody body(mesh, material, LumpedMassFromDensity(mesh, 1000));
  body.SetFixedNodes(PointsOnPlane(mesh, 0, 0.0));
  SoftBodyState state = body.RestState();
  StaticNewtonOptions options;
  // `large` has no exact tangent (its QR frame's derivative is left out, as in SOFA), so its
  // Newton converges linearly and needs more iterations.
  options.max_iterations = method == FemMethod::kLarge ? 400 : 50;
  // The solver's defaults otherwise: exact tangent, line search (on the energy for polar and
  // svd; a search on |f| stalled on this beam, see docs/meshes.md).
  StaticNewtonSolver solver(body, options);
  const std::vector<PointForce> full = EndLoads(mesh, load);
  for (int s = 1; s <= steps; ++s) {
    std::vector<PointForce> f = full;
    for (PointForce& p : f) p.force *= static_cast<double>(s) / steps;
    body.SetPointForces(f);
    const NewtonReport r = solver.Solve(state);
    EXPECT_EQ(r.status, NewtonStatus::kConverged)
        << FemMethodName(method) << " step " << s << ": " << NewtonStatusName(r.status);
  }
  std::vector<Vec3> u(mesh.points.size());
  for (size_t v = 0; v < u.size(); ++v) u[v] = state.x.segment<3>(3 * v) - mesh.points[v];
  return u;
}

calculix::Result SolveCalculix(const TetMesh& mesh, calculix::Element element, double load,
                               bool nlgeom, const std::string& name) {
  calculix::Problem p;
  p.mesh = mesh;
  p.element = element;
  p.young_modulus = kE;
  p.poisson_ratio = kNu;
  p.fixed_points = PointsOnPlane(mesh, 0, 0.0);
  if (element == calculix::Element::kC3D4) {
    for (const PointForce& f : EndLoads(mesh, load)) p.point_forces.push_back({f.node, f.force});
  } else {
    for (const Triangle& t : BoundaryTrianglesOnPlane(mesh, 0, kL)) {
      p.tractions.push_back({t, Vec3(0, 0, -load / (kB * kH))});
    }
  }
  p.nlgeom = nlgeom;
  return calculix::RunCalculix(p, testing::ScratchDir("ccx_large_rotation_" + name));
}

// 60 x 3 x 3 cells, 3240 tetrahedra (SOFA's grid cut, as Pliant's scenes use).
TetMesh BeamMesh() { return MakeRegularGridTetMesh({61, 4, 4}, {0, 0, 0}, {kL, kB, kH}); }

TEST(CalculixLargeRotation, SameMeshAsCalculixC3D4) {
  if (!calculix::CalculixAvailable()) GTEST_SKIP() << "ccx (calculix-ccx) missing";
  const TetMesh mesh = BeamMesh();
  const Tip ccx = MeasureTip(
      mesh, SolveCalculix(mesh, calculix::Element::kC3D4, kP, true, "c3d4").displacements);
  std::printf("CalculiX C3D4 NLGEOM: tip u = (%.5f, %.5f, %.5f) m, rotation %.1f deg\n", ccx.u.x(),
              ccx.u.y(), ccx.u.z(), ccx.rotation * 180 / M_PI);
  EXPECT_GT(ccx.rotation, 45.0 * M_PI / 180) << "the test must reach large rotation";
  for (FemMethod method : {FemMethod::kPolar, FemMethod::kSvd, FemMethod::kLarge}) {
    const Tip pliant = MeasureTip(mesh, SolvePliant(mesh, method, kP, 8));
    const double error = (pliant.u - ccx.u).norm() / ccx.u.norm();
    std::printf("Pliant %-5s: tip u = (%.5f, %.5f, %.5f) m, rotation %.1f deg, |du|/|u| = %.4f\n",
                std::string(FemMethodName(method)).c_str(), pliant.u.x(), pliant.u.y(),
                pliant.u.z(), pliant.rotation * 180 / M_PI, error);
    // Same elements, same loads: 1 % covers the constitutive difference (O(strain^2) in
    // bending, strain <= 6 % here) and, for `large`, its QR frame; measured 0.13 % (polar,
    // svd) and 0.16 % (large).
    EXPECT_LT(error, 0.01) << FemMethodName(method);
    EXPECT_NEAR(pliant.rotation, ccx.rotation, 0.01 * ccx.rotation) << FemMethodName(method);
  }
}

TEST(CalculixLargeRotation, AgainstQuadraticTetrahedra) {
  if (!calculix::CalculixAvailable()) GTEST_SKIP() << "ccx (calculix-ccx) missing";
  // C3D10 on 40 x 2 x 2 cells: converged for this beam (harness test: 0.2 % of the elastica).
  const TetMesh coarse = MakeRegularGridTetMesh({41, 3, 3}, {0, 0, 0}, {kL, kB, kH});
  const TetMesh mesh = BeamMesh();
  // Stiffness calibration from the linear responses of both codes (CalculiX without NLGEOM,
  // Pliant's `small` method: both exactly linear, so the load level does not matter).
  const double d10 = -MeasureTip(coarse, SolveCalculix(coarse, calculix::Element::kC3D10, kP, false,
                                                       "c3d10_linear")
                                             .displacements)
                          .u.z();
  const double d4 = -MeasureTip(mesh, SolvePliant(mesh, FemMethod::kSmall, kP, 1)).u.z();
  const double c = d10 / d4;
  std::printf("linear tip deflection per N: C3D10 %.5e, Pliant %.5e: locking factor c = %.4f\n",
              d10 / kP, d4 / kP, c);
  EXPECT_GT(c, 1.0) << "linear tetrahedra are stiffer than quadratic ones";
  const Tip ref = MeasureTip(
      coarse, SolveCalculix(coarse, calculix::Element::kC3D10, kP, true, "c3d10").displacements);
  std::printf("CalculiX C3D10 NLGEOM: tip u = (%.5f, %.5f, %.5f) m, rotation %.1f deg\n", ref.u.x(),
              ref.u.y(), ref.u.z(), ref.rotation * 180 / M_PI);
  EXPECT_GT(ref.rotation, 60.0 * M_PI / 180);
  for (FemMethod method : {FemMethod::kPolar, FemMethod::kSvd}) {
    const Tip pliant = MeasureTip(mesh, SolvePliant(mesh, method, c * kP, 10));
    const double error = (pliant.u - ref.u).norm() / ref.u.norm();
    std::printf(
        "Pliant %-5s at c P: tip u = (%.5f, %.5f, %.5f) m, rotation %.1f deg, "
        "|du|/|u| = %.4f\n",
        std::string(FemMethodName(method)).c_str(), pliant.u.x(), pliant.u.y(), pliant.u.z(),
        pliant.rotation * 180 / M_PI, error);
    // Different elements: 3 % (docs/meshes.md): calibration removes the stiffness difference
    // to first order; what remains is locking that is not a pure EI factor (shear, the clamp)
    // and the constitutive difference. Measured 0.7 %.
    EXPECT_LT(error, 0.03) << FemMethodName(method);
    EXPECT_NEAR(pliant.rotation, ref.rotation, 0.03 * ref.rotation) << FemMethodName(method);
  }
}

}  // namespace
}  // namespace pliant::fem

// Quadratic (10-node) tetrahedra: the promoted mesh, the HRZ masses, the quadratic patch test
// (a pure-bending field reproduced exactly, which linear tetrahedra cannot), rigid motions,
// forces against the energy and tangents against the forces by finite differences, and the
// cantilever against Timoshenko on a mesh where linear tetrahedra lock. The comparison with
// CalculiX's C3D10 on the same mesh is in calculix_quadratic_test.cc.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "fem_test_util.h"
#include "mesh_test_util.h"
#include "pliant/core/error.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/mesh_refine.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/quadratic_tetrahedron_fem.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

using testing::MakeBoxTetMesh;
using testing::Material;

Eigen::VectorXd Flatten(const std::vector<Vec3>& points) {
  Eigen::VectorXd x(3 * points.size());
  for (size_t i = 0; i < points.size(); ++i) x.segment<3>(3 * i) = points[i];
  return x;
}

TEST(QuadraticTetMesh, MidEdgeNodesNumberedAsSubdivisionAndSurfaceSplit) {
  TetMesh mesh = MakeBoxTetMesh(2, 2, 1, Vec3(0.2, 0.2, 0.1));
  mesh.node_tags.resize(mesh.points.size());
  for (size_t i = 0; i < mesh.points.size(); ++i) mesh.node_tags[i] = 10 + 2 * long(i);
  const TetMesh q = QuadraticTetMesh(mesh);
  const TetMesh s = SubdivideTetMesh(mesh, 1);
  ASSERT_EQ(q.points.size(), s.points.size());
  for (size_t i = 0; i < q.points.size(); ++i) EXPECT_EQ(q.points[i], s.points[i]) << i;
  EXPECT_EQ(q.tetrahedra, mesh.tetrahedra);
  ASSERT_EQ(q.edge_nodes.size(), mesh.tetrahedra.size());
  for (size_t e = 0; e < q.edge_nodes.size(); ++e)
    for (int k = 0; k < 6; ++k) {
      const Tetra& t = mesh.tetrahedra[e];
      const Vec3 mid = 0.5 * (mesh.points[t[kTetEdges[k][0]]] + mesh.points[t[kTetEdges[k][1]]]);
      EXPECT_EQ(q.points[q.edge_nodes[e][k]], mid) << e << " " << k;
    }
  const std::vector<Triangle> boundary = ExtractBoundary(mesh).triangles;
  EXPECT_EQ(q.triangles.size(), 4 * boundary.size());
  // Every node on the boundary (corner or mid-edge) is a surface vertex; no interior one is.
  std::set<int> surface;
  for (const Triangle& t : q.triangles) surface.insert(t.begin(), t.end());
  for (size_t i = 0; i < q.points.size(); ++i) {
    const Vec3& p = q.points[i];
    const bool on = p.x() < 1e-12 || p.y() < 1e-12 || p.z() < 1e-12 || p.x() > 0.2 - 1e-12 ||
                    p.y() > 0.2 - 1e-12 || p.z() > 0.1 - 1e-12;
    EXPECT_EQ(surface.count(int(i)) == 1, on) << i;
  }
  // The split triangles still face out: the surface encloses the box's volume.
  double volume = 0;
  for (const Triangle& t : q.triangles)
    volume += q.points[t[0]].dot(q.points[t[1]].cross(q.points[t[2]])) / 6;
  EXPECT_NEAR(volume, 0.2 * 0.2 * 0.1, 1e-15);
  ASSERT_EQ(q.node_tags.size(), q.points.size());
  EXPECT_EQ(q.node_tags[mesh.points.size()], mesh.node_tags.back() + 1);
  EXPECT_THROW(QuadraticTetMesh(q), core::InputError);
}

TEST(QuadraticTetMesh, HrzMassesArePositiveAndSumToTheMass) {
  const TetMesh q = QuadraticTetMesh(MakeBoxTetMesh(3, 2, 2, Vec3(0.3, 0.2, 0.2)));
  const Eigen::VectorXd m = LumpedMassFromDensity(q, 1200);
  EXPECT_NEAR(m.sum(), 1200 * 0.3 * 0.2 * 0.2, 1e-12);
  EXPECT_GT(m.minCoeff(), 0.0);
  // One tetrahedron: 1/36 at each corner, 4/27 at each mid-edge node.
  TetMesh one;
  one.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  one.tetrahedra = {{0, 1, 2, 3}};
  const Eigen::VectorXd m1 = LumpedMassFromDensity(QuadraticTetMesh(one), 6.0);
  for (int a = 0; a < 4; ++a) EXPECT_NEAR(m1[a], 1.0 / 36, 1e-15);
  for (int a = 4; a < 10; ++a) EXPECT_NEAR(m1[a], 4.0 / 27, 1e-15);
}

TEST(QuadraticTetFem, AffineFieldGivesExactEnergyAndNoInteriorForce) {
  const TetMesh q = QuadraticTetMesh(MakeBoxTetMesh(3, 3, 3, Vec3(0.3, 0.3, 0.3)));
  for (FemMethod method : {FemMethod::kSmall, FemMethod::kPolar, FemMethod::kSvd}) {
    const TetFemParameters p = Material(method);
    const QuadraticTetFem fem(q, p);
    EXPECT_NEAR(fem.volume(), 0.027, 1e-15);
    Mat3 a;
    a << 0.01, 0.004, -0.002, 0.003, -0.006, 0.001, 0.002, 0.005, 0.008;
    Eigen::VectorXd x(3 * q.points.size());
    for (size_t i = 0; i < q.points.size(); ++i)
      x.segment<3>(3 * i) = q.points[i] + a * q.points[i] + Vec3(0.1, -0.2, 0.3);
    QuadraticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, data, f);
    // The energy of a homogeneous strain, as TetrahedronFem gives it on the corners.
    const TetrahedronFem linear(q, p);
    EXPECT_NEAR(data.energy, linear.Energy(x), 1e-12 * linear.Energy(x))
        << FemMethodName(method);
    double fmax = 0;
    for (int i = 0; i < fem.num_nodes(); ++i) fmax = std::max(fmax, f.segment<3>(3 * i).norm());
    for (int i = 0; i < fem.num_nodes(); ++i) {
      const Vec3& X = q.points[i];
      if ((X.array() > 1e-9).all() && (X.array() < 0.3 - 1e-9).all()) {
        EXPECT_LT(f.segment<3>(3 * i).norm(), 1e-10 * fmax) << "interior node " << i;
      }
    }
    EXPECT_LT(std::abs(f.sum()), 1e-12 * fmax);
  }
}

// Pure bending of a prism, the exact small-strain solution with sigma_xx = E kappa z the only
// stress: u = (kappa x z, -nu kappa y z, -kappa (x^2 + nu (z^2 - y^2)) / 2), quadratic. With the
// boundary held on it, quadratic tetrahedra reproduce it at every interior node to round-off;
// linear ones cannot (their strain is constant per element). The interior vertices are moved
// at random: on a uniform grid the linear stencil is exact for quadratic fields too.
TEST(QuadraticTetFem, ReproducesPureBendingExactly) {
  const double kappa = 0.2, nu = 0.3, l = 0.4, h = 0.1;
  const auto exact = [&](const Vec3& X) {
    const double x = X.x() - l / 2, y = X.y() - h / 2, z = X.z() - h / 2;
    return Vec3(kappa * x * z, -nu * kappa * y * z,
                -kappa * (x * x + nu * (z * z - y * y)) / 2);
  };
  for (bool quadratic : {true, false}) {
    TetMesh base = MakeBoxTetMesh(4, 2, 2, Vec3(l, h, h));
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> jitter(-0.02, 0.02);
    for (Vec3& p : base.points)
      if ((p.array() > 1e-9).all() && (p.array() < Eigen::Array3d(l, h, h) - 1e-9).all())
        p += Vec3(jitter(rng), jitter(rng) / 4, jitter(rng) / 4);
    const TetMesh mesh = quadratic ? QuadraticTetMesh(base) : SubdivideTetMesh(base, 1);
    SoftBody body(mesh, Material(FemMethod::kSmall, 1e4, nu),
                  LumpedMassFromDensity(mesh, 1000));
    const std::vector<Triangle> surface =
        quadratic ? mesh.triangles : ExtractBoundary(mesh).triangles;
    const std::vector<int> boundary = BoundaryVertices(surface);
    body.SetFixedNodes(boundary);
    SoftBodyState s = body.RestState();
    for (int i : boundary) s.x.segment<3>(3 * i) += exact(mesh.points[i]);
    StaticNewtonOptions o;
    o.tangent = TangentKind::kCorotational;
    StaticNewtonSolver newton(body, o);
    const NewtonReport r = newton.Solve(s);
    ASSERT_EQ(r.status, NewtonStatus::kConverged);
    double err = 0, umax = 0;
    for (size_t i = 0; i < mesh.points.size(); ++i) {
      const Vec3 u = exact(mesh.points[i]);
      umax = std::max(umax, u.norm());
      err = std::max(err, (s.x.segment<3>(3 * i) - mesh.points[i] - u).norm());
    }
    // The same nodes either way (subdivision numbers them as the promotion does).
    if (quadratic) {
      EXPECT_LT(err, 1e-9 * umax) << "quadratic: max error " << err << " of " << umax;
    } else {
      EXPECT_GT(err, 1e-3 * umax) << "linear tetrahedra should not pass this patch test";
    }
  }
}

TEST(QuadraticTetFem, RigidMotionsCostNothing) {
  const TetMesh q = QuadraticTetMesh(MakeBoxTetMesh(2, 2, 2, Vec3(0.1, 0.1, 0.1)));
  const Mat3 rot = Eigen::AngleAxisd(1.1, Vec3(1, 2, -1).normalized()).toRotationMatrix();
  for (FemMethod method : {FemMethod::kPolar, FemMethod::kSvd}) {
    const QuadraticTetFem fem(q, Material(method));
    Eigen::VectorXd x(3 * q.points.size());
    for (size_t i = 0; i < q.points.size(); ++i)
      x.segment<3>(3 * i) = rot * q.points[i] + Vec3(1, 2, 3);
    QuadraticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
    fem.AddForce(x, data, f);
    EXPECT_LT(f.norm(), 1e-9) << FemMethodName(method);
    EXPECT_LT(std::abs(data.energy), 1e-14);
  }
}

// A random state near rest (2 % strains) on a mesh with one curved (moved) mid-edge node.
struct Perturbed {
  TetMesh mesh;
  Eigen::VectorXd x;
};
Perturbed MakePerturbed() {
  Perturbed p;
  p.mesh = QuadraticTetMesh(MakeBoxTetMesh(2, 1, 1, Vec3(0.2, 0.1, 0.1)));
  p.mesh.points[p.mesh.edge_nodes[0][0]] += Vec3(0.002, -0.003, 0.001);  // a curved edge
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  p.x = Flatten(p.mesh.points);
  for (Eigen::Index i = 0; i < p.x.size(); ++i) p.x[i] += 0.002 * u(rng);
  return p;
}

TEST(QuadraticTetFem, ForceIsMinusEnergyGradient) {
  const Perturbed p = MakePerturbed();
  for (FemMethod method : {FemMethod::kSmall, FemMethod::kPolar, FemMethod::kSvd}) {
    const QuadraticTetFem fem(p.mesh, Material(method));
    QuadraticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(p.x.size());
    fem.AddForce(p.x, data, f);
    const double h = 1e-7;
    double worst = 0;
    for (Eigen::Index i = 0; i < p.x.size(); ++i) {
      Eigen::VectorXd xp = p.x, xm = p.x;
      xp[i] += h;
      xm[i] -= h;
      const double g = (fem.Energy(xp) - fem.Energy(xm)) / (2 * h);
      worst = std::max(worst, std::abs(g + f[i]));
    }
    EXPECT_LT(worst, 1e-6 * f.lpNorm<Eigen::Infinity>()) << FemMethodName(method);
  }
}

TEST(QuadraticTetFem, TangentsMatchFiniteDifferences) {
  const Perturbed p = MakePerturbed();
  for (FemMethod method : {FemMethod::kSmall, FemMethod::kPolar, FemMethod::kSvd}) {
    const QuadraticTetFem fem(p.mesh, Material(method));
    BlockSparseMatrix k = fem.MakePattern();
    const std::vector<QuadraticScatter> slots = fem.ElementSlots(k);
    QuadraticTetData data = fem.MakeData();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(p.x.size());
    fem.AddForce(p.x, data, f);
    k.SetZero();
    fem.AddStiffness(data, TangentKind::kExact, 1.0, slots, k);
    const Eigen::MatrixXd exact = k.ToDense();
    const double h = 1e-7;
    Eigen::MatrixXd fd(p.x.size(), p.x.size());
    for (Eigen::Index j = 0; j < p.x.size(); ++j) {
      Eigen::VectorXd xp = p.x, xm = p.x, fp = Eigen::VectorXd::Zero(p.x.size()), fm = fp;
      xp[j] += h;
      xm[j] -= h;
      QuadraticTetData d = data;
      fem.AddForce(xp, d, fp);
      fem.AddForce(xm, d, fm);
      fd.col(j) = -(fp - fm) / (2 * h);
    }
    EXPECT_LT((exact - fd).lpNorm<Eigen::Infinity>(), 1e-5 * fd.lpNorm<Eigen::Infinity>())
        << FemMethodName(method);
    // The corotational tangent: the exact one at rest, and what the fused pass assembles.
    k.SetZero();
    fem.AddStiffness(data, TangentKind::kCorotational, 2.0, slots, k);
    const Eigen::MatrixXd corot = k.ToDense();
    BlockSparseMatrix k2 = fem.MakePattern();
    k2.SetZero();
    Eigen::VectorXd f2 = Eigen::VectorXd::Zero(p.x.size());
    QuadraticTetData d2 = fem.MakeData();
    fem.AddForceAndStiffness(p.x, d2, f2, 2.0, slots, k2);
    EXPECT_LT((k2.ToDense() - corot).lpNorm<Eigen::Infinity>(),
              1e-12 * corot.lpNorm<Eigen::Infinity>());
    EXPECT_LT((f2 - f).lpNorm<Eigen::Infinity>(), 1e-12 * f.lpNorm<Eigen::Infinity>());
    Eigen::VectorXd rest = Flatten(p.mesh.points);
    fem.AddForce(rest, data, f);
    k.SetZero();
    fem.AddStiffness(data, TangentKind::kExact, 1.0, slots, k);
    const Eigen::MatrixXd at_rest = k.ToDense();
    k.SetZero();
    fem.AddStiffness(data, TangentKind::kCorotational, 1.0, slots, k);
    EXPECT_LT((k.ToDense() - at_rest).lpNorm<Eigen::Infinity>(),
              1e-9 * at_rest.lpNorm<Eigen::Infinity>());
  }
}

TEST(QuadraticTetFem, RejectsBadInput) {
  TetMesh one;
  one.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  one.tetrahedra = {{0, 1, 2, 3}};
  EXPECT_THROW(QuadraticTetFem(one, Material(FemMethod::kPolar)), core::InputError);  // linear
  TetMesh q = QuadraticTetMesh(one);
  EXPECT_THROW(QuadraticTetFem(q, Material(FemMethod::kLarge)), core::InputError);
  EXPECT_THROW(QuadraticTetFem(q, Material(FemMethod::kPolar, 1e4, 0.5)), core::InputError);
  TetMesh folded = q;
  folded.points[folded.edge_nodes[0][0]] = Vec3(2, 0, 0);  // mid-edge node beyond its corner
  try {
    QuadraticTetFem bad(folded, Material(FemMethod::kPolar));
    ADD_FAILURE() << "a folded element was accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("quadrature point"), std::string::npos) << e.what();
  }
  TetMesh out_of_range = q;
  out_of_range.edge_nodes[0][3] = 99;
  EXPECT_THROW(QuadraticTetFem(out_of_range, Material(FemMethod::kPolar)), core::InputError);
}

// A cantilever of 10 x 1 x 1 cubes (60 tetrahedra), clamped at x = 0, end load P: linear
// tetrahedra lock (the harness test measures 78 % too stiff in CalculiX's C3D4 on this mesh);
// quadratic ones come within a few % of Timoshenko's beam.
TEST(QuadraticTetFem, CoarseCantileverMatchesTimoshenko) {
  const double l = 1.0, h = 0.1, young = 1e6, nu = 0.3, load = 1.0;
  const double inertia = h * h * h * h / 12, shear = young / (2 * (1 + nu));
  const double timoshenko =
      load * l * l * l / (3 * young * inertia) + load * l / (5.0 / 6 * shear * h * h);
  double deflection[2];
  for (int quadratic = 0; quadratic < 2; ++quadratic) {
    const TetMesh base = MakeBoxTetMesh(10, 1, 1, Vec3(l, h, h));
    const TetMesh mesh = quadratic ? QuadraticTetMesh(base) : base;
    SoftBody body(mesh, Material(FemMethod::kSmall, young, nu), LumpedMassFromDensity(mesh, 1000));
    std::vector<int> clamp, tip;
    for (size_t i = 0; i < mesh.points.size(); ++i) {
      if (mesh.points[i].x() < 1e-12) clamp.push_back(int(i));
      if (mesh.points[i].x() > l - 1e-12) tip.push_back(int(i));
    }
    body.SetFixedNodes(clamp);
    // The end load as a uniform shear traction: consistent loads of the tip face's triangles
    // (linear: A/3 per corner; 6-node: A/3 per mid-edge node, none on the corners).
    std::vector<PointForce> forces;
    const std::vector<Triangle> faces = ExtractBoundary(base).triangles;
    const auto mid = testing::MidEdgeNodeMap(QuadraticTetMesh(base));
    for (const Triangle& t : faces) {
      bool on = true;
      for (int v : t) on = on && base.points[v].x() > l - 1e-12;
      if (!on) continue;
      const double area = 0.5 * (base.points[t[1]] - base.points[t[0]])
                                     .cross(base.points[t[2]] - base.points[t[0]])
                                     .norm();
      const Vec3 share(0, 0, -load * area / (h * h) / 3);
      for (int k = 0; k < 3; ++k) {
        if (!quadratic) {
          forces.push_back({t[k], share});
          continue;
        }
        const int a = t[k], b = t[(k + 1) % 3];
        forces.push_back({mid.at({std::min(a, b), std::max(a, b)}), share});
      }
    }
    body.SetPointForces(forces);
    SoftBodyState s = body.RestState();
    StaticNewtonSolver newton(body, {});
    ASSERT_EQ(newton.Solve(s).status, NewtonStatus::kConverged);
    double sum = 0;
    for (int i : tip) sum += mesh.points[i].z() - s.x[3 * i + 2];
    deflection[quadratic] = sum / tip.size();
  }
  const double e4 = 1 - deflection[0] / timoshenko, e10 = 1 - deflection[1] / timoshenko;
  std::printf("coarse cantilever: Timoshenko %.5e m; tet4 %.5e (%.1f %% stiff), tet10 %.5e "
              "(%.2f %%)\n",
              timoshenko, deflection[0], 100 * e4, deflection[1], 100 * e10);
  EXPECT_GT(e4, 0.5) << "linear tetrahedra lock on this mesh";
  EXPECT_LT(std::abs(e10), 0.05);
}

}  // namespace
}  // namespace pliant::fem

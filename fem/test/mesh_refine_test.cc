// Red refinement: conformity, volumes, preserved indices, and that the refined mesh converges
// to beam theory where the coarse one locks.
#include "pliant/fem/mesh_refine.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>

#include "fem_test_util.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {
namespace {

double BoundaryArea(const TetMesh& m) {
  double a = 0;
  for (const Triangle& t : ExtractBoundary(m).triangles)
    a += 0.5 * (m.points[t[1]] - m.points[t[0]]).cross(m.points[t[2]] - m.points[t[0]]).norm();
  return a;
}

TEST(SubdivideTetMesh, ConformingPositiveVolumePreservingIndicesKept) {
  TetMesh mesh = MakeRegularGridTetMesh({3, 4, 3}, {0, 0, 0}, {0.02, 0.03, 0.02});
  // Skew it (a general affine map keeps the tets positive but not regular).
  for (Vec3& p : mesh.points) p = Vec3(p.x() + 0.3 * p.y(), p.y() + 0.1 * p.z(), 1.2 * p.z());
  mesh.node_tags.resize(mesh.points.size());
  for (size_t i = 0; i < mesh.points.size(); ++i) mesh.node_tags[i] = 10 + 2 * long(i);
  std::set<std::pair<int, int>> edges;
  for (const Tetra& t : mesh.tetrahedra)
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) edges.insert({std::min(t[a], t[b]), std::max(t[a], t[b])});
  const TetMesh fine = SubdivideTetMesh(mesh);
  ASSERT_EQ(fine.tetrahedra.size(), 8 * mesh.tetrahedra.size());
  ASSERT_EQ(fine.points.size(), mesh.points.size() + edges.size());  // one node per edge
  for (size_t i = 0; i < mesh.points.size(); ++i) EXPECT_EQ(fine.points[i], mesh.points[i]);
  ASSERT_EQ(fine.node_tags.size(), fine.points.size());
  EXPECT_EQ(fine.node_tags[mesh.points.size()], mesh.node_tags.back() + 1);
  // Each parent's eight children fill it exactly, all positive and reasonably shaped.
  double worst_quality = 1;
  for (size_t e = 0; e < mesh.tetrahedra.size(); ++e) {
    double children = 0;
    for (int c = 0; c < 8; ++c) {
      const double v = SignedVolume(fine, static_cast<int>(8 * e + c));
      EXPECT_GT(v, 0) << "child " << c << " of " << e;
      children += v;
      worst_quality = std::min(worst_quality, TetQuality(fine, static_cast<int>(8 * e + c)));
    }
    EXPECT_NEAR(children, SignedVolume(mesh, static_cast<int>(e)), 1e-18);
  }
  double parent_worst = 1;
  for (size_t e = 0; e < mesh.tetrahedra.size(); ++e)
    parent_worst = std::min(parent_worst, TetQuality(mesh, static_cast<int>(e)));
  EXPECT_GT(worst_quality, 0.5 * parent_worst);  // the shortest diagonal keeps shapes
  // Conforming: the boundary is a manifold (ExtractBoundary throws otherwise), four times as
  // many triangles, the same area; no interior face left unmatched.
  EXPECT_EQ(ExtractBoundary(fine).triangles.size(), 4 * ExtractBoundary(mesh).triangles.size());
  EXPECT_NEAR(BoundaryArea(fine), BoundaryArea(mesh), 1e-15);
  // Two levels: 64 per tetrahedron.
  EXPECT_EQ(SubdivideTetMesh(mesh, 2).tetrahedra.size(), 64 * mesh.tetrahedra.size());
  EXPECT_EQ(SubdivideTetMesh(mesh, 0).tetrahedra, mesh.tetrahedra);
}

TEST(SubdivideTetMesh, SplitsTheGivenSurfaceTriangles) {
  TetMesh mesh = MakeRegularGridTetMesh({2, 2, 2}, {0, 0, 0}, {1, 1, 1});
  mesh.triangles = ExtractBoundary(mesh).triangles;
  const TetMesh fine = SubdivideTetMesh(mesh);
  ASSERT_EQ(fine.triangles.size(), 4 * mesh.triangles.size());
  // The split triangles are exactly the refined mesh's boundary.
  auto key = [](Triangle t) {
    std::sort(t.begin(), t.end());
    return t;
  };
  std::set<Triangle> a, b;
  for (const Triangle& t : fine.triangles) a.insert(key(t));
  for (const Triangle& t : ExtractBoundary(fine).triangles) b.insert(key(t));
  EXPECT_EQ(a, b);
}

// A 10 x 1 x 1 cantilever under a tip shear, on the coarsest grid (one cell across) refined 0,
// 1, 2 times: linear tetrahedra lock in bending, and refining the handed-over mesh converges
// towards Timoshenko beam theory.
TEST(SubdivideTetMesh, RefinedCantileverConvergesToBeamTheory) {
  const double young = 1e5, nu = 0.3, load = 1.0, length = 10;
  const double beam = load * std::pow(length, 3) / (3 * young / 12.0) +
                      load * length / (5.0 / 6.0 * young / (2 * (1 + nu)));
  const TetMesh coarse = MakeRegularGridTetMesh({11, 2, 2}, {0, 0, 0}, {10, 1, 1});
  std::vector<double> errors;
  for (int levels : {0, 1, 2}) {
    const TetMesh mesh = SubdivideTetMesh(coarse, levels);
    TetFemParameters p;
    p.young_modulus = young;
    p.poisson_ratio = nu;
    p.method = FemMethod::kSmall;
    SoftBody body(mesh, p, LumpedMassFromDensity(mesh, 1));
    std::vector<int> root, tip;
    for (size_t i = 0; i < mesh.points.size(); ++i) {
      if (mesh.points[i].x() < 1e-9) root.push_back(static_cast<int>(i));
      if (mesh.points[i].x() > length - 1e-9) tip.push_back(static_cast<int>(i));
    }
    body.SetFixedNodes(root);
    body.SetPointForces(testing::TractionLoads(
        mesh, [&](const Vec3& q) { return q.x() > length - 1e-9; }, Vec3(0, 0, -load)));
    SoftBodyState state = body.RestState();
    StaticNewtonSolver solver(body, {});
    ASSERT_EQ(solver.Solve(state).status, NewtonStatus::kConverged);
    double w = 0;
    for (int i : tip) w -= (state.x[3 * i + 2] - mesh.points[i].z()) / tip.size();
    errors.push_back(std::abs(w - beam) / beam);
    std::printf("levels %d: %zu tets, tip %.6e, beam %.6e, error %.4f\n", levels,
                mesh.tetrahedra.size(), w, beam, errors.back());
  }
  EXPECT_GT(errors[0], 0.3);  // the coarse grid locks
  EXPECT_LT(errors[1], 0.7 * errors[0]);
  EXPECT_LT(errors[2], 0.7 * errors[1]);
}

}  // namespace
}  // namespace pliant::fem

// Boundary extraction, orientation, normals, volumes and quality.
#include "pliant/fem/mesh_topology.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "mesh_test_util.h"

namespace pliant::fem {
namespace {

using testing::InputErrorOf;
using testing::MakeBoxTetMesh;

TetMesh TwoTets() {
  TetMesh m;
  m.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  m.tetrahedra = {{0, 1, 2, 3}, {1, 2, 3, 4}};
  return m;
}

TEST(MeshTopology, TetFacesPointAwayFromTheOppositeVertex) {
  const std::vector<Vec3> p = {
      {0.1, -0.2, 0.3}, {1.3, 0.1, 0.2}, {0.2, 0.9, -0.1}, {0.3, 0.2, 1.1}};
  ASSERT_GT(SignedVolume(p[0], p[1], p[2], p[3]), 0.0);
  const Tetra tet = {0, 1, 2, 3};
  for (int i = 0; i < 4; ++i) {
    const Triangle f = TetFace(tet, i);
    for (int v : f) EXPECT_NE(v, i) << "face " << i << " is opposite vertex " << i;
    const Vec3 n = (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
    EXPECT_LT(n.dot(p[i] - p[f[0]]), 0.0) << "face " << i << " must face away from vertex " << i;
  }
}

TEST(MeshTopology, TwoTetsBoundary) {
  const TetMesh m = TwoTets();
  const BoundarySurface b = ExtractBoundary(m);
  // 8 faces, the shared (1, 2, 3) removed twice: 6 remain, ordered by (tetrahedron, face).
  ASSERT_EQ(b.triangles.size(), 6u);
  EXPECT_EQ(b.tetrahedron, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(b.face, (std::vector<int>{1, 2, 3, 0, 1, 2}));
  EXPECT_EQ(b.triangles[0], (Triangle{0, 3, 2}));
  EXPECT_EQ(b.triangles[5], (Triangle{1, 2, 4}));
  // Divergence theorem: the boundary encloses the tetrahedra's volume, so it faces outward.
  double v = 0.0;
  for (const Triangle& t : b.triangles) {
    v += m.points[t[0]].dot(m.points[t[1]].cross(m.points[t[2]])) / 6.0;
  }
  EXPECT_DOUBLE_EQ(v, 0.5);
  EXPECT_EQ(BoundaryVertices(b.triangles), (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(MeshTopology, BoxBoundaryNormalsAndVertices) {
  const TetMesh m = MakeBoxTetMesh(2, 2, 2, Vec3(2, 2, 2));
  ASSERT_EQ(m.tetrahedra.size(), 48u);
  const BoundarySurface b = ExtractBoundary(m);
  EXPECT_EQ(b.triangles.size(), 6u * 4u * 2u);
  const std::vector<int> boundary = BoundaryVertices(b.triangles);
  EXPECT_EQ(boundary.size(), 26u);
  EXPECT_EQ(std::find(boundary.begin(), boundary.end(), 13), boundary.end())
      << "the centre (1, 1, 1) is interior";
  // Every face normal is an outward axis direction.
  const std::vector<Vec3> fn = FaceNormals(m.points, b.triangles);
  for (size_t f = 0; f < fn.size(); ++f) {
    const Triangle& t = b.triangles[f];
    const Vec3 c = (m.points[t[0]] + m.points[t[1]] + m.points[t[2]]) / 3.0 - Vec3(1, 1, 1);
    EXPECT_NEAR(fn[f].cwiseAbs().maxCoeff(), 1.0, 1e-15);
    EXPECT_GT(fn[f].dot(c), 0.9);
  }
  // Angle weighting: each cube face contributes 90 degrees at a corner however it is split, so
  // a corner normal is the diagonal; an edge-midpoint normal is the 45-degree bisector; a face
  // centre has the face normal.
  const std::vector<Vec3> vn = VertexNormals(m.points, b.triangles);
  EXPECT_NEAR((vn[0] - Vec3(-1, -1, -1).normalized()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((vn[26] - Vec3(1, 1, 1).normalized()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((vn[1] - Vec3(0, -1, -1).normalized()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((vn[4] - Vec3(0, 0, -1)).norm(), 0.0, 1e-12);
  EXPECT_EQ(vn[13], Vec3::Zero());
}

TEST(MeshTopology, NonManifoldAndInconsistentOrientation) {
  TetMesh m = TwoTets();
  m.points.emplace_back(0.9, 0.9, 0.9);
  m.tetrahedra.push_back({1, 2, 3, 5});
  EXPECT_EQ(InputErrorOf([&] { ExtractBoundary(m); }),
            "error: face (1, 2, 3) is shared by more than two tetrahedra (0, 2 and another): the "
            "mesh is not a manifold");
  TetMesh folded = TwoTets();
  folded.tetrahedra[1] = {1, 3, 2, 4};  // inverted
  EXPECT_EQ(InputErrorOf([&] { ExtractBoundary(folded); }),
            "error: tetrahedra 0 and 1 share face (1, 2, 3) with the same orientation: one of "
            "them is inverted");
}

TEST(MeshTopology, VolumesAndQuality) {
  const Vec3 a(1, 1, 1), b(1, -1, -1), c(-1, 1, -1), d(-1, -1, 1);  // regular, edge 2 sqrt 2
  const double v = SignedVolume(a, b, c, d);
  EXPECT_NEAR(std::abs(v), std::pow(2 * std::sqrt(2.0), 3) / (6 * std::sqrt(2.0)), 1e-12);
  const double sign = v > 0 ? 1.0 : -1.0;
  EXPECT_NEAR(TetQuality(a, b, c, d), sign, 1e-12);
  EXPECT_NEAR(TetQuality(b, a, c, d), -sign, 1e-12) << "inverted: negative";
  // Invariant to rotation, translation and scale.
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 p0(0, 0, 0), p1(1, 0, 0), p2(0.2, 0.8, 0), p3(0.3, 0.1, 0.5);
  const auto tf = [&](const Vec3& p) -> Vec3 { return 3.5 * (r * p) + Vec3(4, -2, 7); };
  EXPECT_NEAR(TetQuality(tf(p0), tf(p1), tf(p2), tf(p3)), TetQuality(p0, p1, p2, p3), 1e-12);
  EXPECT_NEAR(SignedVolume(tf(p0), tf(p1), tf(p2), tf(p3)),
              std::pow(3.5, 3) * SignedVolume(p0, p1, p2, p3), 1e-12);
  // A nearly flat tetrahedron (height 1e-6 of its size) has a quality near 0: ~ (1e-6)^(2/3).
  EXPECT_LT(TetQuality(p0, p1, p2, Vec3(0.3, 0.1, 1e-6)), 1e-3);

  const TetMesh box = MakeBoxTetMesh(3, 2, 4, Vec3(0.3, 0.2, 0.4));
  const std::vector<double> vols = TetVolumes(box);
  for (double x : vols) EXPECT_NEAR(x, 0.001 / 6.0, 1e-15);
  const MeshQualityStats s = ComputeQualityStats(box);
  EXPECT_EQ(s.num_tetrahedra, 144);
  EXPECT_EQ(s.num_inverted, 0);
  EXPECT_NEAR(s.total_volume, 0.3 * 0.2 * 0.4, 1e-15);
  // Kuhn tetrahedron of the unit cube: V = 1/6, edges 1,1,1,sqrt2,sqrt2,sqrt3: sum l^2 = 10.
  const double kuhn = 12.0 * std::cbrt(9.0 / 36.0) / 10.0;
  EXPECT_NEAR(s.min_quality, kuhn, 1e-12);
  EXPECT_NEAR(s.mean_quality, kuhn, 1e-12);
}

}  // namespace
}  // namespace pliant::fem

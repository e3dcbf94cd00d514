// The Gmsh box generator: the box filled exactly, edges graded around the refinement point,
// determinism, and bad sizes refused.
#include <gtest/gtest.h>

#include "mesh_test_util.h"
#include "pliant/fem/cylinder_mesh.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

using testing::InputErrorOf;

BoxMeshSpec Refined() {
  BoxMeshSpec s;
  s.min = Vec3(-0.02, -0.01, -0.015);
  s.max = Vec3(0.02, 0.01, 0);
  s.element_size = 0.005;
  s.refine_point = Vec3(0, 0, 0);
  s.refine_size = 0.0008;
  s.refine_radius = 0.002;
  s.growth = 0.4;
  return s;
}

// Mean edge length of the tetrahedra with a vertex within [r0, r1) of p.
double MeanEdge(const TetMesh& m, const Vec3& p, double r0, double r1) {
  double sum = 0;
  int n = 0;
  for (const Tetra& t : m.tetrahedra) {
    const double d = (m.points[t[0]] - p).norm();
    if (d < r0 || d >= r1) continue;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b, ++n) sum += (m.points[t[a]] - m.points[t[b]]).norm();
  }
  return n > 0 ? sum / n : 0;
}

TEST(MeshBox, FillsTheBoxAndGradesTheEdgesAroundThePoint) {
  const BoxMeshSpec s = Refined();
  const TetMesh m = MakeBoxMesh(s);
  double volume = 0;
  for (int t = 0; t < static_cast<int>(m.tetrahedra.size()); ++t) {
    ASSERT_GT(SignedVolume(m, t), 0.0);
    volume += SignedVolume(m, t);
  }
  EXPECT_NEAR(volume, (s.max - s.min).prod(), 1e-12);
  const double near = MeanEdge(m, s.refine_point, 0, s.refine_radius);
  const double far = MeanEdge(m, s.refine_point, 0.014, 1);
  EXPECT_LT(near, 1.5 * s.refine_size);
  EXPECT_GT(near, 0.5 * s.refine_size);
  EXPECT_GT(far, 0.6 * s.element_size);
  EXPECT_EQ(m.triangles.size(), ExtractBoundary(m).triangles.size());
  const TetMesh again = MakeBoxMesh(s);
  EXPECT_EQ(again.points, m.points);
  EXPECT_EQ(again.tetrahedra, m.tetrahedra);
}

TEST(MeshBox, BadSizesAreRefused) {
  BoxMeshSpec s = Refined();
  s.max.y() = s.min.y();
  EXPECT_NE(InputErrorOf([&] { MakeBoxMesh(s); }).find("max must exceed min"), std::string::npos);
  s = Refined();
  s.refine_size = 0.01;
  EXPECT_NE(InputErrorOf([&] { MakeBoxMesh(s); }).find("must not exceed element_size"),
            std::string::npos);
  s = Refined();
  s.refine_size = 1e-5;
  EXPECT_NE(InputErrorOf([&] { MakeBoxMesh(s); }).find("tetrahedra (limit 2e6)"),
            std::string::npos);
}

}  // namespace
}  // namespace pliant::fem

#include "pliant/fem/regular_grid.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <map>

#include "pliant/core/error.h"

namespace pliant::fem {
namespace {

double SignedVolume(const TetMesh& m, const Tetra& t) {
  const Vec3& p0 = m.points[t[0]];
  return (m.points[t[1]] - p0).dot((m.points[t[2]] - p0).cross(m.points[t[3]] - p0)) / 6;
}

// Counts how many tetrahedra share each (sorted) triangular face.
std::map<std::array<int, 3>, int> FaceCounts(const TetMesh& m) {
  std::map<std::array<int, 3>, int> faces;
  for (const Tetra& t : m.tetrahedra) {
    for (int skip = 0; skip < 4; ++skip) {
      std::array<int, 3> f;
      int k = 0;
      for (int a = 0; a < 4; ++a)
        if (a != skip) f[k++] = t[a];
      std::sort(f.begin(), f.end());
      ++faces[f];
    }
  }
  return faces;
}

TEST(RegularGrid, CantileverSizesOrderAndConformity) {
  const TetMesh m = MakeRegularGridTetMesh({8, 26, 8}, {-5, 0, -5}, {5, 40, 5});
  ASSERT_EQ(m.points.size(), 1664u);
  ASSERT_EQ(m.tetrahedra.size(), 7350u);
  // SOFA's node order: i + nx (j + ny k).
  EXPECT_TRUE(m.points[0].isApprox(Vec3(-5, 0, -5)));
  EXPECT_TRUE(m.points[1].isApprox(Vec3(-5 + 10.0 / 7, 0, -5)));
  EXPECT_TRUE(m.points[8].isApprox(Vec3(-5, 40.0 / 25, -5)));
  EXPECT_TRUE(m.points[8 * 26].isApprox(Vec3(-5, 0, -5 + 10.0 / 7)));
  EXPECT_TRUE(m.points[1663].isApprox(Vec3(5, 40, 5)));
  double volume = 0;
  for (const Tetra& t : m.tetrahedra) {
    const double v = SignedVolume(m, t);
    EXPECT_GT(v, 0);
    volume += v;
  }
  EXPECT_NEAR(volume, 4000, 1e-9);
  // Conforming: interior faces shared by exactly 2 tets; boundary faces are the 2 halves of
  // each of the 2 (7 25 + 7 7 + 25 7) boundary quads.
  int boundary = 0;
  for (const auto& [face, count] : FaceCounts(m)) {
    ASSERT_LE(count, 2);
    boundary += count == 1;
  }
  EXPECT_EQ(boundary, 2 * 2 * (7 * 25 + 7 * 7 + 25 * 7));
}

TEST(RegularGrid, FirstHexahedronCutAsSofa) {
  // Hexahedron 0 (x even: mirrored along x) of the 8x26x8 grid, by hand from SOFA's rule.
  const std::vector<Tetra> t = GridTetrahedra({8, 26, 8});
  const std::vector<Tetra> expected = {{1, 208, 216, 0}, {1, 0, 216, 9},     {0, 9, 8, 216},
                                       {216, 9, 217, 1}, {216, 217, 208, 1}, {217, 208, 1, 209}};
  for (int k = 0; k < 6; ++k) EXPECT_EQ(t[k], expected[k]) << "tetrahedron " << k;
  // Hexahedron 1 (x odd, no mirror): the unswapped list.
  const int c0 = 1, c1 = 2, c2 = 10, c3 = 9, c4 = 209, c5 = 210, c6 = 218, c7 = 217;
  EXPECT_EQ(t[6], (Tetra{c0, c5, c1, c6}));
  EXPECT_EQ(t[11], (Tetra{c7, c5, c4, c0}));
  (void)c2;
  (void)c3;
}

TEST(CylinderGrid, SofaCylinderScene) {
  const TetMesh m = MakeCylinderGridTetMesh({9, 9, 27}, Vec3::Zero(), Vec3::UnitZ(), 5, 40);
  ASSERT_EQ(m.points.size(), 2187u);
  ASSERT_EQ(m.tetrahedra.size(), 9984u);
  // The node SOFA's README tracks: i = 4, j = 8, k = 26.
  EXPECT_TRUE(m.points[4 + 9 * (8 + 9 * 26)].isApprox(Vec3(0, 5, 40)));
  double volume = 0;
  for (const Tetra& t : m.tetrahedra) {
    const double v = SignedVolume(m, t);
    EXPECT_GT(v, 0);
    volume += v;
  }
  // The square rings mapped to circles give a polygonal section inside the disc.
  EXPECT_LT(volume, M_PI * 25 * 40);
  EXPECT_GT(volume, 0.9 * M_PI * 25 * 40);
  for (const auto& [face, count] : FaceCounts(m)) ASSERT_LE(count, 2);
}

TEST(RegularGrid, RejectsBadInput) {
  try {
    MakeRegularGridTetMesh({1, 2, 2}, Vec3::Zero(), Vec3::Ones());
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("at least 2 nodes"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MakeRegularGridTetMesh({2, 2, 2}, Vec3::Ones(), Vec3::Zero()), core::InputError);
  EXPECT_THROW(MakeCylinderGridTetMesh({3, 3, 3}, Vec3::Zero(), Vec3::UnitZ(), -1, 1),
               core::InputError);
}

}  // namespace
}  // namespace pliant::fem

// The Gmsh cylinder generator: geometry, orientation, determinism, thread safety, bad values.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <thread>

#include "mesh_test_util.h"
#include "pliant/fem/cylinder_mesh.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

using testing::InputErrorOf;

CylinderMeshSpec Spec(double r, double h, double size) {
  CylinderMeshSpec s;
  s.radius = r;
  s.height = h;
  s.element_size = size;
  return s;
}

TEST(MeshCylinder, Geometry) {
  const CylinderMeshSpec spec = Spec(0.05, 0.1, 0.02);
  const TetMesh m = MakeCylinderMesh(spec);
  ASSERT_GT(m.tetrahedra.size(), 100u);
  ASSERT_EQ(m.node_tags.size(), m.points.size());
  EXPECT_EQ(std::set<long>(m.node_tags.begin(), m.node_tags.end()).size(), m.points.size());
  double rmax = 0, zmin = 1, zmax = -1;
  for (const Vec3& p : m.points) {
    rmax = std::max(rmax, std::hypot(p.x(), p.y()));
    zmin = std::min(zmin, p.z());
    zmax = std::max(zmax, p.z());
  }
  EXPECT_NEAR(rmax, spec.radius, 1e-9);  // boundary nodes lie on the exact circle
  EXPECT_NEAR(zmin, 0.0, 1e-12);
  EXPECT_NEAR(zmax, spec.height, 1e-12);
  const MeshQualityStats stats = ComputeQualityStats(m);
  EXPECT_EQ(stats.num_inverted, 0);
  EXPECT_GT(stats.min_quality, 0.1) << "optimised Delaunay mesh has no slivers";
  // Inscribed polygon of ~2 pi r / h sides: volume a little below pi r^2 h.
  const double exact = M_PI * spec.radius * spec.radius * spec.height;
  EXPECT_LT(stats.total_volume, exact);
  EXPECT_GT(stats.total_volume, 0.97 * exact);
  // Triangles are the outward boundary: they enclose the same volume.
  const BoundarySurface b = ExtractBoundary(m);
  EXPECT_EQ(m.triangles, b.triangles);
  double v = 0.0;
  for (const Triangle& t : m.triangles) {
    v += m.points[t[0]].dot(m.points[t[1]].cross(m.points[t[2]])) / 6.0;
  }
  EXPECT_NEAR(v, stats.total_volume, 1e-12 * exact);
  // Mean edge length close to the requested element size.
  double sum = 0;
  int n = 0;
  for (const Tetra& t : m.tetrahedra) {
    for (int a = 0; a < 4; ++a) {
      for (int c = a + 1; c < 4; ++c, ++n) sum += (m.points[t[a]] - m.points[t[c]]).norm();
    }
  }
  EXPECT_NEAR(sum / n, spec.element_size, 0.25 * spec.element_size);
}

TEST(MeshCylinder, RefinementScalesAsSizeCubed) {
  const size_t coarse = MakeCylinderMesh(Spec(0.05, 0.1, 0.02)).tetrahedra.size();
  const size_t fine = MakeCylinderMesh(Spec(0.05, 0.1, 0.01)).tetrahedra.size();
  const double ratio = static_cast<double>(fine) / coarse;
  EXPECT_GT(ratio, 5.0);
  EXPECT_LT(ratio, 12.0);  // 8 in the limit; boundary layers make it differ a little
}

TEST(MeshCylinder, DeterministicAndThreadSafe) {
  const CylinderMeshSpec spec = Spec(0.03, 0.06, 0.012);
  const TetMesh first = MakeCylinderMesh(spec);
  const TetMesh again = MakeCylinderMesh(spec);
  testing::ExpectSameMesh(first, again);
  // Two threads at once: Gmsh's global state is behind one lock, so both get the same mesh.
  TetMesh a, b;
  std::thread ta([&] { a = MakeCylinderMesh(spec); });
  std::thread tb([&] { b = MakeCylinderMesh(spec); });
  ta.join();
  tb.join();
  testing::ExpectSameMesh(a, first);
  testing::ExpectSameMesh(b, first);
}

TEST(MeshCylinder, WrittenAndReadBack) {
  const TetMesh m = MakeCylinderMesh(Spec(0.02, 0.05, 0.01));
  const auto file = testing::ScratchDir("cylinder_write") / "cylinder.msh";
  WriteGmshMesh(m, file, GmshFormat::kMsh41Ascii);
  testing::ExpectSameMesh(LoadGmshMesh(file), m);
}

TEST(MeshCylinder, BadValues) {
  const core::SourceLocation where{"scene.xml", 12};
  EXPECT_EQ(InputErrorOf([&] { MakeCylinderMesh(Spec(-1, 0.1, 0.01), where); }),
            "scene.xml:12: error: cylinder radius = -1 m must be > 0");
  EXPECT_EQ(InputErrorOf([&] { MakeCylinderMesh(Spec(0.05, 0, 0.01), where); }),
            "scene.xml:12: error: cylinder height = 0 m must be > 0");
  EXPECT_EQ(InputErrorOf([&] { MakeCylinderMesh(Spec(0.05, 0.1, NAN), where); }),
            "scene.xml:12: error: cylinder element_size = nan m must be > 0");
  EXPECT_EQ(InputErrorOf([&] { MakeCylinderMesh(Spec(0.05, 0.1, 1e-3)); }),
            "error: cylinder element_size = 0.001 m would give about 4712388 tetrahedra (limit "
            "2e6): use a larger element_size");
}

}  // namespace
}  // namespace pliant::fem

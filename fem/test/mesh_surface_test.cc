// Surface meshes through assimp: STL (ASCII, binary), OBJ with quads, the recordings' STL files.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "mesh_test_util.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

using testing::DataDir;
using testing::InputErrorOf;

// Closed, consistently oriented, outward: the signed volume is +1 and every corner normal is
// (+-1, +-1, +-1) / sqrt(3) pointing away from the centre.
void ExpectUnitCube(const SurfaceMesh& m) {
  ASSERT_EQ(m.vertices.size(), 8u) << "STL's per-face vertex copies must be welded";
  ASSERT_EQ(m.triangles.size(), 12u);
  ASSERT_EQ(m.normals.size(), 8u);
  double volume = 0.0;
  for (const Triangle& t : m.triangles) {
    volume += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
  }
  EXPECT_NEAR(volume, 1.0, 1e-12);
  for (size_t v = 0; v < 8; ++v) {
    const Vec3 expected = (m.vertices[v] - Vec3::Constant(0.5)).normalized();
    EXPECT_NEAR((m.normals[v] - expected).norm(), 0.0, 1e-7) << "vertex " << v;
  }
}

TEST(MeshSurface, AsciiStl) { ExpectUnitCube(LoadSurfaceMesh(DataDir() / "cube_ascii.stl")); }

TEST(MeshSurface, BinaryStl) { ExpectUnitCube(LoadSurfaceMesh(DataDir() / "cube_binary.stl")); }

TEST(MeshSurface, ObjQuadsAreTriangulated) {
  ExpectUnitCube(LoadSurfaceMesh(DataDir() / "cube_quads.obj"));
}

TEST(MeshSurface, WeldTolerance) {
  // A cube whose corner (1, 1, 1) is written 1e-7 off in one facet: exact welding keeps 9
  // vertices, a 1e-6 tolerance merges them back to 8.
  std::string text = testing::ReadText(DataDir() / "cube_ascii.stl");
  const size_t at = text.find("vertex 1 1 1");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 12, "vertex 1 1 1.0000001");
  const auto file = testing::ScratchDir("surface_weld") / "cube.stl";
  std::ofstream(file) << text;
  EXPECT_EQ(LoadSurfaceMesh(file).vertices.size(), 9u);
  SurfaceLoadOptions options;
  options.weld_tolerance = 1e-6;
  EXPECT_EQ(LoadSurfaceMesh(file, options).vertices.size(), 8u);
}

TEST(MeshSurface, RecordingStlMatchesTetMeshBoundary) {
  for (const char* name : {"control-cylinder", "gravity-box", "patch-cylinder"}) {
    SCOPED_TRACE(name);
    const SurfaceMesh s = LoadSurfaceMesh(testing::RecordingsDir() / name / "object.stl");
    const TetMesh m = LoadGmshMesh(testing::RecordingsDir() / name / "object.msh");
    const BoundarySurface b = ExtractBoundary(m);
    // Same closed surface: same triangle count and the same enclosed volume.
    EXPECT_EQ(s.triangles.size(), b.triangles.size());
    double vs = 0.0, vb = 0.0;
    for (const Triangle& t : s.triangles) {
      vs += s.vertices[t[0]].dot(s.vertices[t[1]].cross(s.vertices[t[2]])) / 6.0;
    }
    for (const Triangle& t : b.triangles) {
      vb += m.points[t[0]].dot(m.points[t[1]].cross(m.points[t[2]])) / 6.0;
    }
    EXPECT_GT(vs, 0.0) << "outward orientation";
    EXPECT_NEAR(vs, vb, 1e-5 * vb) << "STL stores single precision";
    EXPECT_EQ(s.vertices.size(), BoundaryVertices(b.triangles).size());
  }
}

TEST(MeshSurface, Errors) {
  EXPECT_EQ(InputErrorOf([] { LoadSurfaceMesh("/nonexistent/a.stl"); }),
            "/nonexistent/a.stl: error: cannot open surface mesh file: no such file");
  const auto dir = testing::ScratchDir("surface_errors");
  std::ofstream(dir / "garbage.stl")
      << "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n";
  const std::string e = InputErrorOf([&] { LoadSurfaceMesh(dir / "garbage.stl"); });
  EXPECT_EQ(e.rfind((dir / "garbage.stl").string() + ": error: ", 0), 0u) << e;
  std::ofstream(dir / "flat.obj") << "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";
  EXPECT_EQ(InputErrorOf([&] { LoadSurfaceMesh(dir / "flat.obj"); }),
            (dir / "flat.obj").string() + ": error: the surface mesh has no triangles");
  SurfaceLoadOptions bad;
  bad.weld_tolerance = -1;
  EXPECT_EQ(InputErrorOf([&] { LoadSurfaceMesh(DataDir() / "cube_ascii.stl", bad); }),
            (DataDir() / "cube_ascii.stl").string() + ": error: weld_tolerance = -1 must be >= 0");
}

}  // namespace
}  // namespace pliant::fem

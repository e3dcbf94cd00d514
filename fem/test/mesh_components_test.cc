// The mesh scene components, configured as the XML loader configures them (SetAttribute with
// the scene file's location) and initialised.
#include "pliant/fem/mesh_components.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "mesh_test_util.h"
#include "pliant/core/scene.h"

namespace pliant::fem {
namespace {

using testing::DataDir;
using testing::InputErrorOf;

// As if declared on `line` of a scene file in fem/test/data/.
template <typename C>
void Declare(C& c, const std::string& name, int line) {
  c.set_name(name);
  c.set_location({(DataDir() / "scene.xml").string(), line});
}

TEST(MeshComponents, GmshLoaderPublishesTheMesh) {
  MeshGmshLoader loader;
  Declare(loader, "loader", 3);
  loader.SetAttribute("filename", "two_tets_22.msh", loader.location());  // relative to scene
  loader.Init();
  EXPECT_EQ(loader.position.value().size(), 5u);
  EXPECT_EQ(loader.FindField("tetrahedra")->ValueString(), "0 1 2 3 1 2 3 4");
  EXPECT_EQ(loader.FindField("triangles")->ValueString(), "0 2 1 0 1 3");
  EXPECT_EQ(loader.FindField("nodeTags")->ValueString(), "10 20 30 40 50");
  EXPECT_EQ(loader.mesh().tetrahedra.size(), 2u);
  EXPECT_TRUE(loader.flippedTetrahedra.value().empty());
}

// elementOrder 2: two tetrahedra sharing a face have 9 edges, so 5 + 9 nodes; the corner
// tetrahedra and tags stay; the 6 boundary faces become 24 triangles over all 14 nodes.
TEST(MeshComponents, ElementOrderTwoPromotesToQuadraticTetrahedra) {
  MeshGmshLoader loader;
  Declare(loader, "loader", 3);
  loader.SetAttribute("filename", "two_tets_22.msh", loader.location());
  loader.SetAttribute("elementOrder", "2", loader.location());
  loader.Init();
  EXPECT_EQ(loader.position.value().size(), 14u);
  EXPECT_EQ(loader.FindField("tetrahedra")->ValueString(), "0 1 2 3 1 2 3 4");
  EXPECT_EQ(loader.triangles.value().size(), 24u);
  EXPECT_TRUE(loader.mesh().quadratic());
  EXPECT_EQ(loader.mesh().edge_nodes.size(), 2u);
  EXPECT_EQ(loader.nodeTags.value().size(), 14u);
  EXPECT_EQ(loader.nodeTags.value()[5], 51);
  EXPECT_NE(InputErrorOf([&] { loader.SetAttribute("elementOrder", "3", loader.location()); })
                .find("scene.xml:3: error:"),
            std::string::npos);
}

TEST(MeshComponents, GmshLoaderErrors) {
  MeshGmshLoader loader;
  Declare(loader, "loader", 4);
  loader.SetAttribute("filename", "nope.msh", loader.location());
  EXPECT_EQ(InputErrorOf([&] { loader.Init(); }),
            (DataDir() / "scene.xml").string() +
                ":4: error: MeshGmshLoader 'loader': cannot open mesh file '" +
                (DataDir() / "nope.msh").string() + "'");
  // An inverted element: refused, unless fixOrientation is set.
  const auto dir = testing::ScratchDir("components_inverted");
  std::ofstream(dir / "inverted.msh")
      << testing::Replace(testing::ReadText(DataDir() / "two_tets_22.msh"), "6 4 2 8 1 20 30 40 50",
                          "6 4 2 8 1 20 40 30 50");
  loader.SetAttribute("filename", (dir / "inverted.msh").string(), loader.location());
  EXPECT_NE(InputErrorOf([&] {
              loader.Init();
            }).find("inverted.msh:24: error: element 6 (tetrahedron 1) is inverted"),
            std::string::npos);
  loader.SetAttribute("fixOrientation", "true", loader.location());
  loader.Init();
  EXPECT_EQ(loader.FindField("flippedTetrahedra")->ValueString(), "1");
  EXPECT_EQ(loader.FindField("tetrahedra")->ValueString(), "0 1 2 3 1 2 3 4");
  EXPECT_NE(InputErrorOf([&] { loader.SetAttribute("position", "0 0 0", loader.location()); }),
            "<no InputError thrown>")
      << "outputs are not settable";
}

TEST(MeshComponents, VtkLoader) {
  MeshVTKLoader loader;
  Declare(loader, "vtk", 5);
  loader.SetAttribute("filename", "two_tets_51.vtk", loader.location());
  loader.Init();
  EXPECT_EQ(loader.FindField("tetrahedra")->ValueString(), "0 1 2 3 1 2 3 4");
  EXPECT_EQ(loader.FindField("nodeTags")->ValueString(), "");
}

TEST(MeshComponents, CylinderMesh) {
  CylinderMesh cylinder;
  Declare(cylinder, "cylinder", 6);
  cylinder.SetAttribute("radius", "0.02", cylinder.location());
  cylinder.SetAttribute("height", "0.05", cylinder.location());
  cylinder.SetAttribute("elementSize", "0.01", cylinder.location());
  cylinder.Init();
  ASSERT_GT(cylinder.tetrahedra.value().size(), 50u);
  double rmax = 0;
  for (const Vec3& p : cylinder.position.value()) rmax = std::max(rmax, std::hypot(p.x(), p.y()));
  EXPECT_NEAR(rmax, 0.02, 1e-9);
  EXPECT_EQ(cylinder.nodeTags.value().size(), cylinder.position.value().size());
  cylinder.SetAttribute("elementSize", "0.0001", {"scene.xml", 9});
  EXPECT_EQ(InputErrorOf([&] { cylinder.Init(); }),
            "scene.xml:9: error: cylinder element_size = 0.0001 m would give about 376991118 "
            "tetrahedra (limit 2e6): use a larger element_size");
}

TEST(MeshComponents, SurfaceLoader) {
  MeshSurfaceLoader loader;
  Declare(loader, "surface", 7);
  loader.SetAttribute("filename", "cube_binary.stl", loader.location());
  loader.Init();
  EXPECT_EQ(loader.position.value().size(), 8u);
  EXPECT_EQ(loader.triangles.value().size(), 12u);
  ASSERT_EQ(loader.normals.value().size(), 8u);
  EXPECT_NEAR(loader.normals.value()[0].norm(), 1.0, 1e-12);
  loader.SetAttribute("filename", "missing.stl", loader.location());
  EXPECT_EQ(InputErrorOf([&] { loader.Init(); }),
            (DataDir() / "scene.xml").string() +
                ":7: error: MeshSurfaceLoader 'surface': cannot open surface mesh file '" +
                (DataDir() / "missing.stl").string() + "'");
}

TEST(MeshComponents, EveryFieldHasHelp) {
  MeshGmshLoader gmsh;
  MeshVTKLoader vtk;
  CylinderMesh cylinder;
  MeshSurfaceLoader surface;
  for (const core::Component* c :
       std::initializer_list<const core::Component*>{&gmsh, &vtk, &cylinder, &surface}) {
    for (const core::BaseField* f : c->fields()) {
      EXPECT_FALSE(f->help().empty()) << c->class_name() << "." << f->name();
    }
  }
  EXPECT_EQ(cylinder.FindField("radius")->units(), "m");
  EXPECT_EQ(gmsh.FindField("position")->options().kind, core::FieldKind::kOutput);
}

// The way a user gets them: from XML, through the fem plugin.
TEST(MeshComponents, FromXmlThroughThePlugin) {
  setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1);
  const std::string file = (DataDir() / "scene.xml").string();
  auto scene = core::Scene::LoadString(
      "<Node>\n"
      "  <RequiredPlugin name='fem'/>\n"
      "  <MeshGmshLoader name='loader' filename='two_tets_41.msh'/>\n"
      "  <CylinderMesh name='cylinder' radius='0.02' height='0.05' elementSize='0.01'/>\n"
      "  <MeshSurfaceLoader name='skin' filename='cube_quads.obj'/>\n"
      "</Node>\n",
      file);
  scene->Init();
  EXPECT_EQ(scene->FindField("loader.tetrahedra")->ValueString(), "0 1 2 3 1 2 3 4");
  EXPECT_EQ(scene->FindField("loader.nodeTags")->ValueString(), "10 20 30 40 50");
  EXPECT_FALSE(scene->FindField("cylinder.tetrahedra")->ValueString().empty());
  std::istringstream triangles(scene->FindField("skin.triangles")->ValueString());
  int count = 0;
  for (int index; triangles >> index; ++count) EXPECT_LT(index, 8);
  EXPECT_EQ(count, 3 * 12) << "the quads of the OBJ cube, triangulated";
  const std::string error = InputErrorOf([&] {
    core::Scene::LoadString(
        "<Node>\n<RequiredPlugin name='fem'/>\n<CylinderMesh name='c' radius='-1'/>\n</Node>\n",
        file)
        ->Init();
  });
  EXPECT_EQ(error.rfind(file + ":3: error: ", 0), 0u) << error;
  EXPECT_NE(error.find("radius"), std::string::npos) << error;
}

TEST(MeshComponents, RotationAndTranslationPlaceTheMeshKeepingItsElementsPositive) {
  setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1);
  auto scene = core::Scene::LoadString(
      "<Node>\n"
      "  <RequiredPlugin name='fem'/>\n"
      "  <CylinderMesh name='a' radius='0.02' height='0.05' elementSize='0.01'/>\n"
      "  <CylinderMesh name='b' radius='0.02' height='0.05' elementSize='0.01'\n"
      "                rotation='0 1.5707963267948966 0' translation='-0.045 0.05 0.165'/>\n"
      "</Node>\n",
      "placed.xml");
  scene->Init();
  const TetMesh& a = scene->Find<CylinderMesh>("a")->mesh();
  const TetMesh& b = scene->Find<CylinderMesh>("b")->mesh();
  ASSERT_EQ(a.points.size(), b.points.size());
  ASSERT_EQ(a.tetrahedra.size(), b.tetrahedra.size());
  // A quarter turn about y takes (x, y, z) to (z, y, -x); then the translation.
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const Vec3 expected = Vec3(a.points[i].z(), a.points[i].y(), -a.points[i].x()) +
                          Vec3(-0.045, 0.05, 0.165);
    EXPECT_LT((b.points[i] - expected).norm(), 1e-15) << i;
  }
  for (std::size_t e = 0; e < b.tetrahedra.size(); ++e) {
    const auto& t = b.tetrahedra[e];
    const Vec3 p0 = b.points[t[0]];
    const double volume =
        (b.points[t[1]] - p0).cross(b.points[t[2]] - p0).dot(b.points[t[3]] - p0) / 6;
    EXPECT_GT(volume, 0) << e;
  }
}

}  // namespace
}  // namespace pliant::fem

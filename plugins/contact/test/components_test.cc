// The contact components from XML: messy CAD meshes tolerated with a count, bad input refused
// with the scene's file and line.
#include "pliant/contact/components.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "pliant/core/error.h"
#include "pliant/core/scene.h"
#include "contact_test_util.h"

namespace pliant::contact {
namespace {

const std::string kMeshes = PLIANT_SOURCE_DIR "/hand/data/s5fh/meshes";

std::string Scene(const std::string& model) {
  return R"(<?xml version="1.0"?>
<Node name="root" dt="1" gravity="0 0 0">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
)" + model + "\n</Node>\n";
}

std::string ErrorOf(const std::string& xml) {
  try {
    auto scene = core::Scene::LoadString(xml, "bad.xml");
    scene->Init();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ContactComponents, MessyCadMeshesAreRepairedOrToleratedWithACount) {
  // Every S5FH link mesh loads; across them, collapsed triangles are removed and open or
  // non-manifold edges counted, never refused.
  int files = 0, with_open = 0, with_removed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kMeshes)) {
    if (entry.path().extension() != ".stl") continue;
    auto scene = core::Scene::LoadString(
        Scene(R"(<RigidMeshModel name="m" scale="1" filename=")" + entry.path().string() + R"("/>)"),
        "mesh.xml");
    scene->Init();
    auto* m = scene->Find<RigidMeshModel>("m");
    ASSERT_NE(m, nullptr);
    EXPECT_FALSE(m->shape().triangles.empty());
    if (m->openEdges.value() > 0) ++with_open;
    if (m->removedTriangles.value() > 0) ++with_removed;
    ++files;
  }
  EXPECT_EQ(files, 23);
  // The meshes as shipped, welded: 12 with open or non-manifold edges, 6 with collapsed triangles.
  EXPECT_EQ(with_open, 12);
  EXPECT_EQ(with_removed, 6);
}

TEST(ContactComponents, BadInputNamesTheSceneLine) {
  EXPECT_NE(ErrorOf(Scene(R"(  <RigidMeshModel name="m" filename="/nonexistent/finger.stl"/>)"))
                .find("bad.xml:5: error: RigidMeshModel '/m': /nonexistent/finger.stl: cannot open"),
            std::string::npos);
  const std::string empty = ::testing::TempDir() + "/empty.obj";
  std::ofstream(empty) << "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";  // one collapsed triangle
  EXPECT_NE(ErrorOf(Scene(R"(  <RigidMeshModel name="m" filename=")" + empty + R"("/>)"))
                .find("no triangles"),
            std::string::npos);
  const std::string nan = ::testing::TempDir() + "/nan.obj";
  std::ofstream(nan) << "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n";
  EXPECT_NE(ErrorOf(Scene(R"(  <RigidMeshModel name="m" filename=")" + nan + R"("/>)")), "(no error)");
  // Link poses that do not have the link.
  EXPECT_NE(ErrorOf(Scene(R"(  <SphereModel name="s" radius="0.01" linkPositions="0 0 0"
               linkRotations="1 0 0 0 1 0 0 0 1" link="2"/>)"))
                .find("bad.xml:5: error: SphereModel '/s': link 2 needs linkPositions with more "
                      "than 2 points (got 1)"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Scene(R"(  <SphereModel name="s" radius="-1"/>)")).find("radius"),
            std::string::npos);
}

}  // namespace
}  // namespace pliant::contact

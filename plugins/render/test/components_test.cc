// The render plugin's components, loaded as a user loads them (<RequiredPlugin name="render"/>).
#include "pliant/render/components.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "pliant/core/plugin.h"
#include "pliant/core/registry.h"
#include "pliant/core/scene.h"
#include "pliant/render/image_compare.h"
#include "pliant/render/image_io.h"
#include "render_test_scenes.h"

namespace pliant::render {
namespace {

namespace fs = std::filesystem;
using core::Vec3;

/// A state container whose points sag a little more at every step: z -= sag * x^2 per step,
/// like a plate bending under a growing load.
class RenderTestPoints final : public core::Component,
                               public core::Solver,
                               public core::StateContainer {
 public:
  PLIANT_FIELD(std::vector<Vec3>, positions, {}, "m", "Points (state)",
               .kind = core::FieldKind::kState);
  PLIANT_FIELD(double, sag, 0.0, "1/m", "Added sag per step");
  void Solve(const core::StepContext&) override {
    for (Vec3& p : positions.edit()) p.z() -= sag() * p.x() * p.x();
  }
  std::span<const Eigen::Vector3d> CurrentPositions() const override { return positions(); }
};

void RegisterTestComponents() {
  static const bool once = [] {
    core::LoadPlugin("render");
    core::ComponentRegistry::Global().Add(
        {"RenderTestPoints", "Test", "Points that sag a little more at every step", "test",
         [] { return std::unique_ptr<core::Component>(std::make_unique<RenderTestPoints>()); }});
    return true;
  }();
  (void)once;
}

// An n x n grid of points over [0, 0.2] x [-0.05, 0.05] at z = 0.05, as attribute text, and its
// triangles.
std::string GridPoints(int n) {
  std::string s;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      s += core::StrCat(0.2 * i / n, " ", -0.05 + 0.1 * j / n, " 0.05  ");
    }
  }
  return s;
}
std::string GridTriangles(int n) {
  std::string s;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j;
      s += core::StrCat(a, " ", a + n + 1, " ", a + n + 2, "  ", a, " ", a + n + 2, " ", a + 1,
                        "  ");
    }
  }
  return s;
}

std::string SceneXml(const std::string& snapshot) {
  return "<Node dt='0.01'>\n"
         "  <RequiredPlugin name='render'/>\n"
         "  <Camera name='front' width='160' height='120' fovY='50' position='0.3 -0.25 0.25'"
         " lookAt='0.1 0 0.03'/>\n"
         "  <Node name='plate'>\n"
         "    <RenderTestPoints name='points' sag='0.5' positions='" +
         GridPoints(8) +
         "'/>\n"
         "    <VisualSurface state='@points' triangles='" +
         GridTriangles(8) +
         "' colorBy='displacement' scalarScale='1000' range='0 20'/>\n"
         "  </Node>\n"
         "  <VisualPlane point='0.1 0 0' halfSize='0.2'/>\n"
         "  <VisualMarkers positions='0.2 0 0.06' radius='0.006'/>\n"
         "  <VisualArrows points='0.2 0 0.06' forces='0 0 -1' metresPerNewton='0.05'/>\n"
         "  <VisualMesh filename='link.obj' translation='0.2 0 0.18' rotation='0 1.5708 0'/>\n"
         "  <VisualPoints points='0 -0.08 0.01  0.1 -0.08 0.01  0.2 -0.08 0.01' pointSize='5'/>\n" +
         snapshot + "</Node>\n";
}

class RenderComponents : public ::testing::Test {
 protected:
  void SetUp() override {
    RegisterTestComponents();
    out_ = fs::current_path() / "render_components_out" /
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(out_);
    fs::create_directories(out_);
  }
  // Scene file name in the test data folder, so that VisualMesh finds link.obj beside it.
  std::string VirtualFile() const { return testing::DataDir() + "/components_test.xml"; }
  fs::path out_;
};

TEST_F(RenderComponents, EveryFieldAndLinkHasHelp) {
  for (const char* name : {"Camera", "VisualSurface", "VisualPoints", "VisualMarkers",
                           "VisualArrows", "VisualMesh", "VisualPlane", "Snapshot"}) {
    const core::ComponentInfo* info = core::ComponentRegistry::Global().Find(name);
    ASSERT_NE(info, nullptr) << name;
    EXPECT_EQ(info->plugin, "render");
    EXPECT_FALSE(info->description.empty()) << name;
    const auto component = info->create();
    for (const core::BaseField* f : component->fields()) {
      EXPECT_FALSE(f->help().empty()) << name << "." << f->name();
    }
    for (const core::BaseLink* l : component->links()) {
      EXPECT_FALSE(l->help().empty()) << name << "." << l->name();
    }
  }
}

TEST_F(RenderComponents, SnapshotsEveryKStepsShowTheDeformation) {
  const std::string dir = (out_ / "snaps").string();
  auto scene = core::Scene::LoadString(
      SceneXml("  <Snapshot name='view' camera='@front' every='2' directory='" + dir + "'/>\n"),
      VirtualFile());
  scene->Init();
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(scene->Step().ok);
  EXPECT_EQ(scene->FindField("view.written")->ValueString(), "2");
  ASSERT_TRUE(fs::exists(dir + "/view_000002.png"));
  ASSERT_TRUE(fs::exists(dir + "/view_000004.png"));
  EXPECT_FALSE(fs::exists(dir + "/view_000001.png"));
  const Image8 a = ReadPng(dir + "/view_000002.png"), b = ReadPng(dir + "/view_000004.png");
  EXPECT_EQ(a.width, 160);
  EXPECT_EQ(a.height, 120);
  // The plate sagged (and changed colour) between the two: the pictures differ.
  EXPECT_FALSE(CompareImages(b, a).passed);
  // The same scene rendered through the library directly gives the same picture.
  Renderer renderer;
  auto* camera = scene->Find<components::Camera>("front");
  ASSERT_NE(camera, nullptr);
  const Image8 direct = renderer.RenderColor(BuildScene(*scene->root()), camera->ToCamera());
  EXPECT_EQ(direct.pixels, b.pixels);
}

TEST_F(RenderComponents, FinalSnapshotWithDepthAtCleanup) {
  const std::string file = (out_ / "final.png").string();
  {
    auto scene = core::Scene::LoadString(
        SceneXml("  <Snapshot filename='" + file + "' width='320' height='240' depth='pfm'/>\n"),
        VirtualFile());
    scene->Init();
    for (int i = 0; i < 3; ++i) scene->Step();
    EXPECT_FALSE(fs::exists(file));  // only after the last step
  }
  ASSERT_TRUE(fs::exists(file));
  const Image8 image = ReadPng(file);
  EXPECT_EQ(image.width, 320);  // the override, not the camera's 160
  const DepthImage depth = ReadPfm((out_ / "final.depth.pfm").string());
  EXPECT_EQ(depth.width, 320);
  // The plane covers the bottom rows: depth there is positive and plausible.
  EXPECT_GT(depth.at(160, 230), 0.1f);
  EXPECT_LT(depth.at(160, 230), 1.0f);
}

TEST_F(RenderComponents, CameraComponentMatchesTheLibraryCamera) {
  auto scene = core::Scene::LoadString(
      "<Node><RequiredPlugin name='render'/>"
      "<Camera name='a' width='640' height='480' fovY='60' position='1 2 3' lookAt='0 0 0'/>"
      "<Camera name='b' width='640' height='480' fx='525' fy='520' principalPoint='319.5 239.5'"
      " worldFromCamera='1 0 0 0.1  0 -1 0 0.2  0 0 -1 1.5  0 0 0 1'/></Node>");
  scene->Init();
  const render::Camera a = scene->Find<components::Camera>("a")->ToCamera();
  const render::Camera expected =
      render::Camera::LookAt(Intrinsics::FromVerticalFov(640, 480, M_PI / 3),
                             Eigen::Vector3d(1, 2, 3), Eigen::Vector3d::Zero());
  EXPECT_TRUE(a.X_WC().isApprox(expected.X_WC()));
  EXPECT_DOUBLE_EQ(a.intrinsics().fy, expected.intrinsics().fy);
  const render::Camera b = scene->Find<components::Camera>("b")->ToCamera();
  // Looking straight down from (0.1, 0.2, 1.5): the point below projects to the centre.
  const Eigen::Vector2d uv = b.ProjectWorld(Eigen::Vector3d(0.1, 0.2, 0.0));
  EXPECT_NEAR(uv.x(), 319.5, 1e-9);
  EXPECT_NEAR(uv.y(), 239.5, 1e-9);
  // Another resolution keeps the framing: pixel edges scale, u + 0.5 -> 2 (u + 0.5).
  const render::Camera b2 = scene->Find<components::Camera>("b")->ToCamera(1280, 960);
  const Eigen::Vector3d p(0.3, 0.0, 0.2);
  EXPECT_NEAR(b2.ProjectWorld(p).x() + 0.5, 2 * (b.ProjectWorld(p).x() + 0.5), 1e-9);
  EXPECT_NEAR(b2.ProjectWorld(p).y() + 0.5, 2 * (b.ProjectWorld(p).y() + 0.5), 1e-9);
}

TEST_F(RenderComponents, MeshFollowsItsLinkPose) {
  // Link 1 is at (0.1, 0.2, 0.3), rotated 90 degrees about z; the mesh sits 0.05 along the
  // link's x. So the mesh origin is at (0.1, 0.25, 0.3) in the world.
  auto scene = core::Scene::LoadString(
      "<Node><RequiredPlugin name='render'/>"
      "<VisualMesh name='m' filename='link.obj' link='1' translation='0.05 0 0'"
      " linkPositions='0 0 0  0.1 0.2 0.3'"
      " linkRotations='1 0 0 0 1 0 0 0 1  0 -1 0 1 0 0 0 0 1'/></Node>",
      VirtualFile());
  scene->Init();
  const Eigen::Isometry3d X_WB = scene->Find<components::VisualMesh>("m")->Pose();
  EXPECT_TRUE(X_WB.translation().isApprox(Eigen::Vector3d(0.1, 0.25, 0.3)));
  EXPECT_TRUE((X_WB.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  Scene drawn = BuildScene(*scene->root());
  ASSERT_EQ(drawn.meshes.size(), 1u);
  EXPECT_TRUE(drawn.meshes[0].X_WB.isApprox(X_WB));
}

std::string InitError(const std::string& xml, const std::string& file = "bad.xml") {
  try {
    auto scene = core::Scene::LoadString(xml, file);
    scene->Init();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST_F(RenderComponents, BadInputIsReportedWithItsLine) {
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/>\n<Camera fx='500'/></Node>")
                .find("bad.xml:2: error: Camera '/Camera': give both fx and fy"),
            std::string::npos);
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/>\n"
                      "<Camera position='0 0 1' lookAt='0 0 0'/></Node>")
                .find("not parallel"),
            std::string::npos);
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/>\n"
                      "<RenderTestPoints name='p' positions='0 0 0  1 0 0  0 1 0'/>\n"
                      "<VisualSurface state='@p' triangles='0 1 3'/></Node>")
                .find("bad.xml:3: error: VisualSurface '/VisualSurface': triangle 0 has index 3, "
                      "but the state has 3 points"),
            std::string::npos);
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/>\n"
                      "<VisualArrows points='0 0 0  1 1 1' forces='0 0 1'/></Node>")
                .find("expected one force per point (2), got 1"),
            std::string::npos);
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/>\n<Snapshot/></Node>")
                .find("the scene has no Camera"),
            std::string::npos);
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/><Camera name='a'/><Camera name='b'/>"
                      "\n<Snapshot/></Node>")
                .find("several cameras; choose one with camera=\"@...\""),
            std::string::npos);
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/>\n"
                      "<VisualMesh filename='link.obj' link='2' linkPositions='0 0 0'"
                      " linkRotations='1 0 0 0 1 0 0 0 1'/></Node>",
                      VirtualFile())
                .find("components_test.xml:2: error: VisualMesh '/VisualMesh': link 2 needs "
                      "linkPositions with more than 2 points (got 1)"),
            std::string::npos);
  EXPECT_NE(InitError("<Node><RequiredPlugin name='render'/>\n"
                      "<VisualMesh filename='missing.stl'/></Node>",
                      "/tmp/scenes/bad.xml")
                .find("/tmp/scenes/bad.xml:2: error: VisualMesh '/VisualMesh': "
                      "/tmp/scenes/missing.stl: error: cannot load mesh"),
            std::string::npos);
}

}  // namespace
}  // namespace pliant::render

// Drawables, colour maps, legend, mesh loading, PNG I/O and input checking.
#include <gtest/gtest.h>

#include <fstream>

#include "pliant/render/image_io.h"
#include "pliant/render/legend.h"
#include "pliant/render/mesh_loader.h"
#include "pliant/render/renderer.h"
#include "render_test_scenes.h"

namespace pliant::render {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TriangleSurface MakeGrid(int n) {
  Vertices v((n + 1) * (n + 1), 3);
  Triangles f(2 * n * n, 3);
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) v.row(i * (n + 1) + j) << double(i) / n, double(j) / n, 0.0;
  }
  int t = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j;
      f.row(t++) << a, a + n + 1, a + n + 2;
      f.row(t++) << a, a + n + 2, a + 1;
    }
  }
  return TriangleSurface(v, f);
}

TEST(RenderTriangleSurface, NormalsFollowTheDeformation) {
  TriangleSurface grid = MakeGrid(4);
  for (Eigen::Index v = 0; v < grid.normals().rows(); ++v) {
    EXPECT_TRUE(grid.normals().row(v).isApprox(Eigen::RowVector3d(0, 0, 1))) << v;
  }
  // Rotate the grid by 90 degrees about x: normals become -y... (R * z = -y).
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).matrix();
  grid.SetVertices((grid.vertices() * R.transpose()).eval());
  for (Eigen::Index v = 0; v < grid.normals().rows(); ++v) {
    EXPECT_TRUE(grid.normals().row(v).isApprox(Eigen::RowVector3d(0, -1, 0), 1e-12)) << v;
  }
  // Bend: z = x^2. The normal of the middle column tilts towards -x by atan(2x).
  TriangleSurface bent = MakeGrid(8);
  Vertices v = bent.vertices();
  v.col(2) = v.col(0).array().square();
  bent.SetVertices(v);
  const Eigen::RowVector3d n = bent.normals().row(4 * 9 + 4);  // x = 0.5, y = 0.5
  EXPECT_NEAR(std::atan2(-n.x(), n.z()), std::atan(1.0), 0.02);
}

TEST(RenderTriangleSurface, ScalarRange) {
  TriangleSurface grid = MakeGrid(1);
  grid.SetScalarField(Eigen::Vector4d(1, 2, 3, 5));
  EXPECT_EQ(grid.coloring()->ResolvedRange(), std::make_pair(1.0, 5.0));
  grid.SetScalarField(Eigen::Vector4d(2, 2, 2, 2));
  EXPECT_EQ(grid.coloring()->ResolvedRange(), std::make_pair(1.5, 2.5));
  grid.SetScalarField(Eigen::Vector4d(1, 2, 3, 5), ColorMap::kJet, ScalarRange::Fixed(0, 10));
  EXPECT_EQ(grid.coloring()->ResolvedRange(), std::make_pair(0.0, 10.0));
}

TEST(RenderTriangleSurface, MismatchedSizesGiveClearErrors) {
  TriangleSurface grid = MakeGrid(2);  // 9 vertices
  EXPECT_NE(ErrorOf([&] {
              grid.SetVertices(Vertices::Zero(8, 3));
            }).find("expected 9 vertices (the surface's topology is fixed), got 8"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              grid.SetScalarField(Eigen::VectorXd::Zero(10));
            }).find("expected one value per vertex (9), got 10"),
            std::string::npos);
  Triangles bad(1, 3);
  bad << 0, 1, 9;
  EXPECT_NE(ErrorOf([&] {
              TriangleSurface(grid.vertices(), bad, Color::Ones(), {"beam.stl", 0});
            })
                .find("beam.stl: error: TriangleSurface: triangle 0 has vertex index 9, expected "
                      "0 <= index < 9"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ScalarRange::Fixed(1.0, 1.0); }).find("min < max"), std::string::npos);
}

TEST(RenderDrawables, InvalidDrawablesAreNamed) {
  Renderer renderer;
  const Camera camera = Camera::LookAt(Intrinsics::FromVerticalFov(32, 24, 1.0),
                                       Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero());
  Scene scene;
  PointCloud cloud;
  cloud.points = Vertices::Zero(5, 3);
  cloud.colors = Colors::Zero(4, 3);
  scene.clouds.push_back(cloud);
  EXPECT_NE(ErrorOf([&] {
              renderer.RenderColor(scene, camera);
            }).find("PointCloud 0: expected one colour per point (5) or none, got 4"),
            std::string::npos);
  scene.clouds.clear();
  scene.spheres.push_back({Eigen::Vector3d::Zero(), 0.0, Color::Ones()});
  EXPECT_NE(ErrorOf([&] { renderer.RenderDepth(scene, camera); }).find("Sphere 0: radius = 0"),
            std::string::npos);
  scene.spheres.clear();
  Arrow arrow;
  arrow.vector_W.setZero();
  scene.arrows.push_back(arrow);
  EXPECT_NE(ErrorOf([&] { renderer.RenderColor(scene, camera); }).find("Arrow 0"),
            std::string::npos);
  scene.arrows.clear();
  scene.meshes.push_back(MeshInstance{});
  EXPECT_NE(
      ErrorOf([&] { renderer.RenderColor(scene, camera); }).find("MeshInstance 0: has no mesh"),
      std::string::npos);
}

TEST(RenderDrawables, DrawsWhatItIsGiven) {
  // A red sphere in front of a jet-coloured surface: the centre pixel is the sphere's red
  // (lit, so darker or lighter but red-dominated), the background stays the background.
  Renderer renderer;
  const Camera camera =
      Camera::LookAt(Intrinsics::FromVerticalFov(64, 48, 0.6), Eigen::Vector3d(0, 0, 2),
                     Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  Scene scene;
  scene.background = Color(0.0f, 1.0f, 0.0f);
  scene.spheres.push_back({Eigen::Vector3d::Zero(), 0.1, Color(1.0f, 0.0f, 0.0f)});
  const Image8 image = renderer.RenderColor(scene, camera);
  const std::uint8_t* centre = image.at(32, 24);
  EXPECT_GT(centre[0], 150);
  EXPECT_LT(centre[1], 60);
  EXPECT_EQ(image.at(0, 0)[1], 255);
  EXPECT_EQ(image.at(0, 0)[0], 0);
  // An unlit point cloud keeps its exact colour.
  scene.spheres.clear();
  PointCloud cloud;
  cloud.points = Vertices::Zero(1, 3);
  cloud.color = Color(0.2f, 0.4f, 0.6f);
  cloud.point_size_px = 5;
  scene.clouds.push_back(cloud);
  const Image8 dots = renderer.RenderColor(scene, camera);
  const Eigen::Vector2d uv = camera.ProjectWorld(Eigen::Vector3d::Zero());
  const std::uint8_t* dot = dots.at(int(std::lround(uv.x())), int(std::lround(uv.y())));
  EXPECT_NEAR(dot[0], 51, 1);
  EXPECT_NEAR(dot[1], 102, 1);
  EXPECT_NEAR(dot[2], 153, 1);
}

TEST(RenderColorMap, KnownValuesAndParsing) {
  EXPECT_TRUE(
      EvaluateColorMap(ColorMap::kViridis, 0.0).isApprox(Color(0.267004f, 0.004874f, 0.329415f)));
  EXPECT_TRUE(
      EvaluateColorMap(ColorMap::kViridis, 1.0).isApprox(Color(0.993248f, 0.906157f, 0.143936f)));
  EXPECT_TRUE(EvaluateColorMap(ColorMap::kJet, 0.5).isApprox(Color(0.5f, 1.0f, 0.5f)));
  EXPECT_TRUE(
      EvaluateColorMap(ColorMap::kJet, 2.0).isApprox(EvaluateColorMap(ColorMap::kJet, 1.0)));
  EXPECT_EQ(ParseColorMap("jet"), ColorMap::kJet);
  EXPECT_NE(
      ErrorOf([] {
        ParseColorMap("rainbow", {"scene.xml", 3});
      }).find("scene.xml:3: error: unknown colour map 'rainbow' (choices: viridis, jet, gray)"),
      std::string::npos);
}

TEST(RenderLegend, PaintsTheMapTopToBottom) {
  Image8 image(200, 100, 3, 255);
  DrawLegend(image, ColorMap::kJet, 0.0, 1.0);
  // The bar's top row is the map's maximum (jet: dark red), its bottom row the minimum.
  int top = -1, bottom = -1;
  const int x = 200 - 8 - 3;
  for (int j = 0; j < 100; ++j) {
    const std::uint8_t* p = image.at(x, j);
    if (!(p[0] == 255 && p[1] == 255 && p[2] == 255) && !(p[0] == 0 && p[1] == 0 && p[2] == 0)) {
      if (top < 0) top = j;
      bottom = j;
    }
  }
  ASSERT_GE(top, 0);
  const Color hi = EvaluateColorMap(ColorMap::kJet, 1.0),
              lo = EvaluateColorMap(ColorMap::kJet, 0.0);
  EXPECT_NEAR(image.at(x, top)[0], 255 * hi[0], 1);
  EXPECT_NEAR(image.at(x, bottom)[2], 255 * lo[2], 1);
  // Labels: some black ink left of the bar.
  int ink = 0;
  for (int j = 0; j < 100; ++j) {
    for (int i = 100; i < x - 10; ++i) ink += image.at(i, j)[0] == 0;
  }
  EXPECT_GT(ink, 20);
}

TEST(RenderLegend, TitleIsDrawnAboveTheBar) {
  Image8 plain(200, 100, 3, 255), titled = plain, other = plain;
  DrawLegend(plain, ColorMap::kViridis, 0.0, 1.0);
  DrawLegend(titled, ColorMap::kViridis, 0.0, 1.0, {}, "|u| (mm)");
  DrawLegend(other, ColorMap::kViridis, 0.0, 1.0, {}, "stress (kPa)");
  const int bar_top = (100 - 60) / 2;
  auto ink_above = [&](const Image8& image) {
    int n = 0;
    for (int j = 0; j < bar_top - 1; ++j) {
      for (int i = 0; i < 200; ++i) n += image.at(i, j)[0] == 0;
    }
    return n;
  };
  EXPECT_EQ(ink_above(plain), 0);
  EXPECT_GT(ink_above(titled), 30);
  EXPECT_GT(ink_above(other), ink_above(titled));  // longer text, more ink
  // Below the title the pictures are the same.
  for (int j = bar_top - 1; j < 100; ++j) {
    for (int i = 0; i < 200; ++i) ASSERT_EQ(plain.at(i, j)[0], titled.at(i, j)[0]);
  }
}

TEST(RenderMeshLoader, LoadsObjAndReportsMissingFiles) {
  const TriangleMesh mesh = LoadTriangleMesh(testing::DataDir() + "/link.obj", 1000.0);
  EXPECT_GE(mesh.vertices_B.rows(), 18);
  EXPECT_EQ(mesh.triangles.rows(), 8 * 2 + 16);  // 8 quads split in two, 16 cap triangles
  EXPECT_EQ(mesh.normals_B.rows(), mesh.vertices_B.rows());
  EXPECT_NEAR(mesh.vertices_B.col(0).maxCoeff(), 70.0, 1e-3);  // scaled to millimetres
  EXPECT_NEAR(mesh.vertices_B.col(1).maxCoeff(), 12.0, 1e-3);
  EXPECT_NE(ErrorOf([] {
              LoadTriangleMesh("no/such/link.stl");
            }).find("no/such/link.stl: error: cannot load mesh"),
            std::string::npos);
}

TEST(RenderPngIo, RoundTripsAndErrors) {
  for (int channels : {1, 3, 4}) {
    Image8 image(5, 4, channels);
    for (std::size_t p = 0; p < image.pixels.size(); ++p) image.pixels[p] = std::uint8_t(p * 7);
    const std::string path = "roundtrip_" + std::to_string(channels) + ".png";
    WritePng(path, image);
    const Image8 back = ReadPng(path);
    EXPECT_EQ(back.channels, channels);
    EXPECT_EQ(back.pixels, image.pixels);
  }
  std::ofstream("not_a.png") << "hello";
  EXPECT_NE(ErrorOf([] { ReadPng("not_a.png"); }).find("not_a.png: error: cannot read PNG"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] {
              WritePng("/no/such/dir/x.png", Image8(2, 2, 3));
            }).find("x.png: error: cannot create a file in '/no/such/dir': No such file or "
                    "directory"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { Image8(0, 3, 3); }).find("size 0x3"), std::string::npos);
}

}  // namespace
}  // namespace pliant::render

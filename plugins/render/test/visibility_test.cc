// Which triangles and vertices of a surface the camera sees.
#include <gtest/gtest.h>

#include <tuple>

#include "pliant/render/renderer.h"

namespace pliant::render {
namespace {

// The unit cube [-h, h]^3: 8 vertices, 12 outward triangles, two per face; face k (in order
// -x, +x, -y, +y, -z, +z) is triangles 2k and 2k + 1.
TriangleSurface MakeCube(double h) {
  Vertices v(8, 3);
  for (int i = 0; i < 8; ++i) {
    v.row(i) << ((i & 1) ? h : -h), ((i & 2) ? h : -h), ((i & 4) ? h : -h);
  }
  Triangles f(12, 3);
  f << 0, 4, 6, 0, 6, 2,  // -x
      1, 3, 7, 1, 7, 5,   // +x
      0, 1, 5, 0, 5, 4,   // -y
      2, 6, 7, 2, 7, 3,   // +y
      0, 2, 3, 0, 3, 1,   // -z
      4, 5, 7, 4, 7, 6;   // +z
  return TriangleSurface(v, f);
}

Intrinsics MakeIntrinsics() { return Intrinsics::FromVerticalFov(160, 120, 0.8); }

TEST(RenderVisibility, CubeSeenFromOneFace) {
  // Seen from +x, in perspective, only the +x face is visible: the side faces are seen from
  // their inner side and the -x face is behind.
  const double h = 0.05;
  Scene scene;
  scene.surfaces.push_back(MakeCube(h));
  const Camera camera =
      Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(0.5, 0, 0), Eigen::Vector3d::Zero());
  Renderer renderer;
  const Visibility vis = renderer.RenderVisibility(scene, camera, 0);
  ASSERT_EQ(vis.triangles.size(), 12u);
  for (int t = 0; t < 12; ++t) {
    const bool plus_x = t == 2 || t == 3;
    EXPECT_EQ(vis.triangles[t], plus_x) << "triangle " << t;
  }
  // The +x face covers (2 h f / 0.45)^2 pixels, shared by its two triangles.
  const double side = 2 * h * camera.intrinsics().fx / (0.5 - h);
  EXPECT_NEAR(vis.triangle_pixels[2] + vis.triangle_pixels[3], side * side, 4 * side);
  for (int v = 0; v < 8; ++v) {
    EXPECT_EQ(vis.vertices[v], (v & 1) != 0) << "vertex " << v;  // x = +h
  }
  // The ID image agrees with the depth image: where a +x triangle is seen, depth is 0.45.
  for (int j = 0; j < vis.depth.height; ++j) {
    for (int i = 0; i < vis.depth.width; ++i) {
      const int t = vis.triangle_at_pixel[j * vis.depth.width + i];
      if (t >= 0) {
        EXPECT_NEAR(vis.depth.at(i, j), 0.5 - h, 1e-5);
      } else {
        EXPECT_EQ(vis.depth.at(i, j), 0.0f);
      }
    }
  }
}

TEST(RenderVisibility, CubeSeenFromBelowMarksTheBottomFace) {
  Scene scene;
  scene.surfaces.push_back(MakeCube(0.05));
  const Camera camera = Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(0.01, 0.02, -0.6),
                                       Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  Renderer renderer;
  const Visibility vis = renderer.RenderVisibility(scene, camera, 0);
  EXPECT_TRUE(vis.triangles[8] && vis.triangles[9]);     // -z
  EXPECT_FALSE(vis.triangles[10] || vis.triangles[11]);  // +z
  for (int v = 0; v < 8; ++v) {
    if (v & 4) {
      EXPECT_FALSE(vis.vertices[v]) << "top vertex " << v;
    } else {
      EXPECT_TRUE(vis.vertices[v]) << "bottom vertex " << v;
    }
  }
}

TEST(RenderVisibility, OtherDrawablesOcclude) {
  Scene scene;
  scene.surfaces.push_back(MakeCube(0.05));
  // A sphere in front of the +x face's centre, and a second surface hiding vertex 7.
  scene.spheres.push_back({Eigen::Vector3d(0.2, 0.0, 0.0), 0.02, Color::Ones()});
  const Camera camera =
      Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(0.5, 0, 0), Eigen::Vector3d::Zero());
  Renderer renderer;
  Visibility vis = renderer.RenderVisibility(scene, camera, 0);
  const Eigen::Vector2d c = camera.ProjectWorld(Eigen::Vector3d(0.05, 0, 0));
  const int i = int(std::lround(c.x())), j = int(std::lround(c.y()));
  EXPECT_EQ(vis.triangle_at_pixel[j * vis.depth.width + i], -1);
  EXPECT_NEAR(vis.depth.at(i, j), 0.5 - 0.2 - 0.02, 5e-4);
  EXPECT_TRUE(vis.triangles[2] && vis.triangles[3]);  // still partly visible
  EXPECT_TRUE(vis.vertices[7]);
  scene.spheres.push_back({Eigen::Vector3d(0.1, 0.05, 0.05), 0.02, Color::Ones()});
  vis = renderer.RenderVisibility(scene, camera, 0);
  EXPECT_FALSE(vis.vertices[7]);  // (h, h, h) hidden by the second sphere
  EXPECT_TRUE(vis.vertices[1]);
}

TEST(RenderVisibility, ReusedOutputEqualsAFreshRender) {
  // The loop form keeps its buffers: after renders of other views (other images, another
  // mesh size) it must give exactly what a fresh render gives.
  Scene cube;
  cube.surfaces.push_back(MakeCube(0.05));
  Scene two = cube;
  two.surfaces.push_back(MakeCube(0.02));
  const Camera front =
      Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(0.5, 0, 0), Eigen::Vector3d::Zero());
  const Camera below = Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(0.01, 0.02, -0.6),
                                      Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  Renderer renderer;
  Visibility reused;
  for (const auto& [scene, camera, index] :
       {std::tuple{&cube, &front, 0}, std::tuple{&two, &below, 1}, std::tuple{&cube, &below, 0},
        std::tuple{&two, &front, 0}}) {
    renderer.RenderVisibility(*scene, *camera, index, {}, &reused);
    Renderer fresh_renderer;
    const Visibility fresh = fresh_renderer.RenderVisibility(*scene, *camera, index);
    EXPECT_EQ(reused.triangles, fresh.triangles);
    EXPECT_EQ(reused.triangle_pixels, fresh.triangle_pixels);
    EXPECT_EQ(reused.vertices, fresh.vertices);
    EXPECT_EQ(reused.triangle_at_pixel, fresh.triangle_at_pixel);
    EXPECT_EQ(reused.depth.metres, fresh.depth.metres);
    EXPECT_EQ(reused.depth.width, fresh.depth.width);
  }
}

TEST(RenderVisibility, BadSurfaceIndex) {
  Scene scene;
  Renderer renderer;
  const Camera camera =
      Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero());
  try {
    renderer.RenderVisibility(scene, camera, 0);
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("surface index 0 out of range (the scene has 0"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace pliant::render

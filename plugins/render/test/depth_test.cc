// Depth images against analytic depth, pixel-centre convention, and depth file round trips.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pliant/render/depth_cloud.h"
#include "pliant/render/image_io.h"
#include "pliant/render/renderer.h"

namespace pliant::render {
namespace {

Intrinsics MakeIntrinsics() {
  Intrinsics k;  // deliberately not square pixels and not centred
  k.fx = 480.0;
  k.fy = 455.0;
  k.cx = 170.3;
  k.cy = 110.8;
  k.width = 320;
  k.height = 240;
  return k;
}

// Depth z of the plane {p_C : n_C . p_C = c} at pixel (i, j): the ray through the pixel centre
// is t * ((i - cx) / fx, (j - cy) / fy, 1), and its z is t.
double AnalyticDepth(const Intrinsics& k, const Eigen::Vector3d& n_C, double c, int i, int j) {
  const Eigen::Vector3d ray((i - k.cx) / k.fx, (j - k.cy) / k.fy, 1.0);
  return c / n_C.dot(ray);
}

void ExpectPlaneDepth(const Camera& camera, const Eigen::Vector3d& point_W,
                      const Eigen::Vector3d& normal_W) {
  Scene scene;
  SupportPlane plane;
  plane.point_W = point_W;
  plane.normal_W = normal_W;
  plane.half_size = 20.0;
  plane.cell_size = 2.0;
  scene.planes.push_back(plane);
  Renderer renderer;
  const DepthImage depth = renderer.RenderDepth(scene, camera);
  ASSERT_EQ(depth.width, camera.width());
  ASSERT_EQ(depth.height, camera.height());
  const Eigen::Isometry3d X_CW = camera.X_CW();
  const Eigen::Vector3d n_C = X_CW.linear() * normal_W.normalized();
  const double c = n_C.dot(X_CW * point_W);
  double worst = 0.0;
  for (int j = 0; j < depth.height; ++j) {
    for (int i = 0; i < depth.width; ++i) {
      const double expected = AnalyticDepth(camera.intrinsics(), n_C, c, i, j);
      ASSERT_GT(depth.at(i, j), 0.0f) << "no depth at pixel " << i << ", " << j;
      worst = std::max(worst, std::abs(depth.at(i, j) - expected));
    }
  }
  EXPECT_LT(worst, 1e-3) << "metres";
  EXPECT_LT(worst, 1e-5) << "metres: eye-space z should be exact up to float rounding";
}

TEST(RenderDepth, FrontoParallelPlaneAtKnownDistance) {
  // Camera at the origin looking along world -z at the plane z = -0.8.
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).matrix();
  const Camera camera(MakeIntrinsics(), X_WC);
  ExpectPlaneDepth(camera, Eigen::Vector3d(0, 0, -0.8), Eigen::Vector3d::UnitZ());
}

TEST(RenderDepth, TiltedPlaneFromGeneralPose) {
  // A steep (60 degree) tilt: depth changes by ~3 mm per pixel, so a half-pixel error in the
  // pixel-centre convention would exceed the 1 mm tolerance.
  const Camera camera = Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(0.3, -0.2, 0.9),
                                       Eigen::Vector3d(0.05, 0.1, 0.0));
  const Eigen::Vector3d view = (Eigen::Vector3d(0.05, 0.1, 0.0) - Eigen::Vector3d(0.3, -0.2, 0.9));
  // A plane through the target whose normal makes 60 degrees with the view direction.
  // Tilted about an axis diagonal in the image, so depth varies along both u and v.
  const Eigen::Vector3d side = view.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d axis = (side + view.cross(side).normalized()).normalized();
  const Eigen::Vector3d normal = Eigen::AngleAxisd(M_PI / 3, axis) * (-view.normalized());
  ExpectPlaneDepth(camera, Eigen::Vector3d(0.05, 0.1, 0.0), normal);
}

TEST(RenderDepth, BackgroundIsZero) {
  Scene scene;
  scene.spheres.push_back({Eigen::Vector3d(0, 0, 0), 0.05, Color::Ones()});
  const Camera camera =
      Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::Zero());
  Renderer renderer;
  const DepthImage depth = renderer.RenderDepth(scene, camera);
  EXPECT_EQ(depth.at(0, 0), 0.0f);
  // Near the principal point the sphere's front is at 1 - r (icosphere: within 0.5 mm).
  const Eigen::Vector2d c = camera.ProjectWorld(Eigen::Vector3d::Zero());
  EXPECT_NEAR(depth.at(int(std::lround(c.x())), int(std::lround(c.y()))), 0.95, 5e-4);
}

TEST(RenderDepth, SquareCoversExactlyThePixelCentresInsideItsProjection) {
  // A fronto-parallel square projects to an axis-aligned rectangle [u0, u1] x [v0, v1]. The
  // pixels drawn must be exactly those whose centres (integer u, v) lie inside it: a half-pixel
  // offset in the pixel-centre convention, or a flipped axis, changes that set.
  const Intrinsics k = MakeIntrinsics();
  const Camera camera(k, Eigen::Isometry3d::Identity());
  // Edges at fractional pixel positions ~0.3 / ~0.7, so that a half-pixel shift either way
  // moves one of them across a pixel centre.
  const double z = 0.6, half = 0.012125;
  const Eigen::Vector3d centre(0.030875, -0.0215, z);
  Vertices v(4, 3);
  v << centre.x() - half, centre.y() - half, z, centre.x() + half, centre.y() - half, z,
      centre.x() + half, centre.y() + half, z, centre.x() - half, centre.y() + half, z;
  Triangles f(2, 3);
  f << 0, 1, 2, 0, 2, 3;
  Scene scene;
  scene.surfaces.emplace_back(v, f);
  Renderer renderer;
  const DepthImage depth = renderer.RenderDepth(scene, camera);
  const Eigen::Vector2d lo = camera.Project(v.row(0).transpose());
  const Eigen::Vector2d hi = camera.Project(v.row(2).transpose());
  for (double edge : {lo.x(), lo.y(), hi.x(), hi.y()}) {
    const double frac = edge - std::floor(edge);
    ASSERT_TRUE(frac > 0.15 && frac < 0.85 && std::abs(frac - 0.5) > 0.15)
        << "test geometry should keep edges away from pixel centres and borders: " << edge;
  }
  int count = 0;
  for (int j = 0; j < depth.height; ++j) {
    for (int i = 0; i < depth.width; ++i) {
      const bool inside = i >= lo.x() && i <= hi.x() && j >= lo.y() && j <= hi.y();
      EXPECT_EQ(depth.at(i, j) > 0.0f, inside) << "pixel " << i << ", " << j;
      count += depth.at(i, j) > 0.0f;
    }
  }
  EXPECT_GT(count, 100);
}

TEST(RenderDepthIo, MillimetrePngRoundTrip) {
  DepthImage depth(7, 5);
  for (std::size_t p = 0; p < depth.metres.size(); ++p) depth.metres[p] = 0.25f + 0.0371f * p;
  depth.at(0, 0) = 0.0f;   // no depth
  depth.at(1, 0) = 70.0f;  // beyond 65.535 m: no depth
  const std::string path = "depth_roundtrip.png";
  WriteDepthPngMillimetres(path, depth);
  const DepthImage back = ReadDepthPngMillimetres(path);
  ASSERT_EQ(back.width, 7);
  ASSERT_EQ(back.height, 5);
  EXPECT_EQ(back.at(0, 0), 0.0f);
  EXPECT_EQ(back.at(1, 0), 0.0f);
  for (std::size_t p = 2; p < depth.metres.size(); ++p) {
    EXPECT_NEAR(back.metres[p], depth.metres[p], 0.5e-3 + 1e-6);
    EXPECT_FLOAT_EQ(back.metres[p] * 1000.0f, float(std::round(double(depth.metres[p]) * 1000.0)));
  }
  EXPECT_THROW(ReadDepthPngMillimetres("depth_does_not_exist.png"), core::InputError);
}

TEST(RenderDepthIo, PfmRoundTripAndLayout) {
  DepthImage depth(3, 2);
  depth.at(0, 0) = 1.5f;   // top-left
  depth.at(0, 1) = 2.25f;  // bottom-left: first in the file
  depth.at(2, 1) = 0.125f;
  const std::string path = "depth_roundtrip.pfm";
  WritePfm(path, depth);
  const DepthImage back = ReadPfm(path);
  EXPECT_EQ(back.metres, depth.metres);
  std::ifstream in(path, std::ios::binary);
  std::string header(std::istreambuf_iterator<char>(in), {});
  ASSERT_EQ(header.substr(0, 12), "Pf\n3 2\n-1.0\n");
  float first;
  std::memcpy(&first, header.data() + 12, 4);
  EXPECT_EQ(first, 2.25f);
  EXPECT_EQ(header.size(), 12u + 3 * 2 * 4);
  std::ofstream("truncated.pfm", std::ios::binary) << "Pf\n3 2\n-1.0\nabc";
  try {
    ReadPfm("truncated.pfm");
    FAIL() << "expected an error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated.pfm: error: PFM is truncated"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace pliant::render

namespace pliant::render {
namespace {

TEST(RenderDepthCloud, PointsLieOnTheRenderedSurfaces) {
  // A sphere of radius 0.1 in front of a wall: every back-projected point is on one of them.
  Scene scene;
  scene.spheres.push_back({Eigen::Vector3d(0.0, 0.0, 0.2), 0.1, Color::Ones()});
  SupportPlane wall;
  wall.point_W = Eigen::Vector3d(-0.3, 0.0, 0.0);
  wall.normal_W = Eigen::Vector3d::UnitX();
  wall.half_size = 3.0;
  wall.cell_size = 1.0;
  scene.planes.push_back(wall);
  const Camera camera =
      Camera::LookAt(Intrinsics::FromVerticalFov(120, 90, 0.9), Eigen::Vector3d(0.8, 0.1, 0.3),
                     Eigen::Vector3d(0.0, 0.0, 0.2));
  Renderer renderer;
  const DepthImage depth = renderer.RenderDepth(scene, camera);
  const Vertices points = DepthToPoints(depth, camera);
  ASSERT_EQ(points.rows(), 120 * 90);  // the wall fills the background
  int on_sphere = 0;
  for (Eigen::Index p = 0; p < points.rows(); ++p) {
    const Eigen::Vector3d x = points.row(p).transpose();
    const double to_wall = std::abs(x.x() + 0.3);
    const double to_sphere = std::abs((x - Eigen::Vector3d(0, 0, 0.2)).norm() - 0.1);
    // The icosphere's flat facets lie up to ~0.4 mm inside the true sphere.
    EXPECT_LT(std::min(to_wall, to_sphere), 5e-4) << "point " << p << ": " << x.transpose();
    on_sphere += to_sphere < to_wall;
  }
  // The sphere covers about pi r^2 pixels, r = f tan(asin(R / distance)) (centred on the axis).
  const double distance = (Eigen::Vector3d(0.8, 0.1, 0.3) - Eigen::Vector3d(0, 0, 0.2)).norm();
  const double r_px = camera.intrinsics().fy * std::tan(std::asin(0.1 / distance));
  EXPECT_NEAR(on_sphere, M_PI * r_px * r_px, 0.1 * M_PI * r_px * r_px);
  // Camera frame, every other pixel: z is the depth image's value.
  const Vertices in_camera = DepthToPoints(depth, camera, false, 2);
  EXPECT_EQ(in_camera.rows(), 60 * 45);
  EXPECT_FLOAT_EQ(float(in_camera(0, 2)), depth.at(0, 0));
  EXPECT_THROW(DepthToPoints(DepthImage(3, 3), camera), core::InputError);
}

}  // namespace
}  // namespace pliant::render

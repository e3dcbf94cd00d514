// Visibility of a box's vertices from the renderer against the geometric expectation.
#include "pliant/calibration/visibility.h"

#include <gtest/gtest.h>

#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/render/camera.h"

namespace pliant::calibration {
namespace {

CameraInfo Kinect() {
  CameraInfo c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 525;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up) {
  render::Intrinsics k{525, 525, 319.5, 239.5, 640, 480};
  return render::Camera::LookAt(k, eye, target, up).X_WC();
}

TEST(Visibility, BoxSeenObliquelyShowsTheTopAndTheNearFace) {
  const fem::TetMesh mesh =
      fem::MakeRegularGridTetMesh({7, 7, 7}, {-0.03, -0.03, 0}, {0.03, 0.03, 0.06});
  const auto tri = fem::ExtractBoundary(mesh).triangles;
  // From +x and above, 0.6 m away; the y faces are seen edge-on.
  const Eigen::Vector3d target(0, 0, 0.03);
  const Eigen::Vector3d eye = target + 0.6 * Eigen::Vector3d(1, 0, 1).normalized();
  VisibilityRenderer v(Kinect(), LookAt(eye, target, Eigen::Vector3d::UnitZ()), tri);
  const std::vector<bool> vis = v.Visible(mesh.points);
  const double eps = 1e-9;
  int seen_top = 0, seen_front = 0;
  for (std::size_t i = 0; i < mesh.points.size(); ++i) {
    const Eigen::Vector3d& p = mesh.points[i];
    const bool top = p.z() > 0.06 - eps, front = p.x() > 0.03 - eps;
    const bool back = p.x() < -0.03 + eps, bottom = p.z() < eps;
    const bool interior = std::abs(p.x()) < 0.03 - eps && std::abs(p.y()) < 0.03 - eps &&
                          p.z() > eps && p.z() < 0.06 - eps;
    if (top) seen_top += vis[i];
    if (front) seen_front += vis[i];
    // On the top-back and front-bottom edges the vertex normal is half turned away: grazing.
    if (((top && !back) || (front && !bottom)) && std::abs(p.y()) < 0.03 - eps)
      EXPECT_TRUE(vis[i]) << p.transpose();
    if ((top && back) || (front && bottom)) EXPECT_FALSE(vis[i]) << p.transpose();
    if ((back && !top) || (bottom && !front) || interior) EXPECT_FALSE(vis[i]) << p.transpose();
  }
  EXPECT_EQ(seen_top, 42);  // 7 x 7, less the back edge
  EXPECT_EQ(seen_front, 42);
}

TEST(Visibility, GrazingAngleRuleFollowsTheNormal) {
  // A flat plate seen at 60 degrees from its normal is visible with the default 75 degrees,
  // not with a 55-degree limit.
  const fem::TetMesh mesh =
      fem::MakeRegularGridTetMesh({5, 5, 2}, {-0.02, -0.02, 0}, {0.02, 0.02, 0.002});
  const auto tri = fem::ExtractBoundary(mesh).triangles;
  const Eigen::Vector3d target(0, 0, 0.002);
  const Eigen::Vector3d eye =
      target + 0.5 * Eigen::Vector3d(std::sin(M_PI / 3), 0, std::cos(M_PI / 3));
  const Eigen::Isometry3d pose = LookAt(eye, target, Eigen::Vector3d::UnitZ());
  VisibilityRenderer wide(Kinect(), pose, tri, 1e-3, 75.0), narrow(Kinect(), pose, tri, 1e-3, 55.0);
  const auto a = wide.Visible(mesh.points), b = narrow.Visible(mesh.points);
  int na = 0, nb = 0;
  for (std::size_t i = 0; i < mesh.points.size(); ++i) {
    const Eigen::Vector3d& p = mesh.points[i];
    if (p.z() > 0.002 - 1e-9 && std::abs(p.x()) < 0.02 - 1e-9 && std::abs(p.y()) < 0.02 - 1e-9)
      na += a[i], nb += b[i];
  }
  EXPECT_EQ(na, 9);  // the 3 x 3 interior top nodes
  EXPECT_EQ(nb, 0);
}

TEST(Visibility, StraightDownSeesOnlyTheTopFace) {
  const fem::TetMesh mesh =
      fem::MakeRegularGridTetMesh({5, 5, 4}, {-0.02, -0.02, 0}, {0.02, 0.02, 0.03});
  const auto tri = fem::ExtractBoundary(mesh).triangles;
  // Looking down -z from 0.5 m with image "up" = +y; a slight offset so the sides stay hidden.
  VisibilityRenderer v(Kinect(),
                       LookAt({0, 0, 0.53}, {0, 0, 0.03}, Eigen::Vector3d::UnitY()), tri);
  const auto vis = v.Visible(mesh.points);
  for (std::size_t i = 0; i < mesh.points.size(); ++i)
    EXPECT_EQ(vis[i], mesh.points[i].z() > 0.03 - 1e-9) << mesh.points[i].transpose();
}

TEST(Visibility, WithoutCameraEverythingButTheBase) {
  const fem::TetMesh mesh = fem::MakeRegularGridTetMesh({3, 3, 3}, {0, 0, 0}, {1, 1, 1});
  const auto tri = fem::ExtractBoundary(mesh).triangles;
  const auto vis = VisibleWithoutCamera(mesh.points, tri, Support{}, 1e-6);
  int n = 0;
  for (std::size_t i = 0; i < vis.size(); ++i) {
    n += vis[i];
    if (mesh.points[i].z() < 1e-9) EXPECT_FALSE(vis[i]);
  }
  EXPECT_EQ(n, 26 - 9 + 0);  // 26 boundary nodes, the 9 of the base excluded
}

}  // namespace
}  // namespace pliant::calibration

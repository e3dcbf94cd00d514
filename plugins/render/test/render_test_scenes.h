// Scenes shared by the render tests.
#pragma once

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "pliant/render/camera.h"
#include "pliant/render/mesh_loader.h"
#include "pliant/render/scene.h"

namespace pliant::render::testing {

/// plugins/render/test/data, found from this header's own path (works in any build tree).
inline std::string DataDir() {
  return (std::filesystem::path(__FILE__).parent_path() / "data").string();
}

/// The closed surface of the box [lo, hi], each face an n x n grid of quads (own vertices per
/// face, so the box keeps sharp edges), outward counter-clockwise triangles.
inline TriangleSurface MakeBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int n) {
  const int per_face = (n + 1) * (n + 1);
  Vertices v(6 * per_face, 3);
  Triangles f(6 * 2 * n * n, 3);
  int vi = 0, fi = 0;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const int base = vi;
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Eigen::Vector3d p;
          p[axis] = side ? hi[axis] : lo[axis];
          p[a] = lo[a] + (hi[a] - lo[a]) * i / n;
          p[b] = lo[b] + (hi[b] - lo[b]) * j / n;
          v.row(vi++) = p.transpose();
        }
      }
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const int p00 = base + i * (n + 1) + j, p10 = p00 + n + 1, p01 = p00 + 1, p11 = p10 + 1;
          // (a, b, axis) is right-handed, so counter-clockwise in (a, b) faces +axis.
          if (side) {
            f.row(fi++) << p00, p10, p11;
            f.row(fi++) << p00, p11, p01;
          } else {
            f.row(fi++) << p00, p11, p10;
            f.row(fi++) << p00, p01, p11;
          }
        }
      }
    }
  }
  return TriangleSurface(v, f);
}

/// A cantilever-like bending of a beam along +x clamped at x = 0: u_z = -tip * (x / length)^2.
/// Moves `surface` from `rest` and colours it by |u| (millimetres) on a fixed range.
inline void Bend(TriangleSurface& surface, const Vertices& rest, double tip, double length) {
  Vertices moved = rest;
  Eigen::VectorXd magnitude(rest.rows());
  for (Eigen::Index i = 0; i < rest.rows(); ++i) {
    const double s = rest(i, 0) / length;
    const double uz = -tip * s * s;
    const double ux = tip * s * (rest(i, 2) - 0.02) / length;  // plane sections rotate
    moved(i, 2) += uz;
    moved(i, 0) += ux;
    magnitude[i] = 1000.0 * std::hypot(ux, uz);
  }
  surface.SetVertices(moved);
  surface.SetScalarField(magnitude, ColorMap::kViridis, ScalarRange::Fixed(0.0, 30.0), true,
                         "|u| (mm)");
}

/// A beam (200 x 60 x 40 mm) on a table, bent by a finger (the link mesh) pushing its tip,
/// with markers, the push force and a scanned point cloud of the top face.
inline Scene MakeReferenceScene(double tip_deflection) {
  Scene scene;
  scene.background = Color(0.93f, 0.95f, 0.98f);
  TriangleSurface beam = MakeBox({0.0, -0.03, 0.0}, {0.2, 0.03, 0.04}, 10);
  const Vertices rest = beam.vertices();
  Bend(beam, rest, tip_deflection, 0.2);
  // Lift so the bent beam does not pass through the table.
  Vertices lifted = beam.vertices();
  lifted.col(2).array() += tip_deflection + 0.01;
  beam.SetVertices(lifted);
  scene.surfaces.push_back(beam);

  SupportPlane table;
  table.point_W = Eigen::Vector3d(0.1, 0.0, 0.0);
  table.half_size = 0.25;
  table.cell_size = 0.05;
  scene.planes.push_back(table);

  const double top = 0.04 + 0.01;
  scene.spheres.push_back({Eigen::Vector3d(0.2, 0.0, top), 0.006, Color(0.9f, 0.1f, 0.1f)});
  // A control point on the bent top face at x = 0.1 (deflection there is tip / 4).
  scene.spheres.push_back({Eigen::Vector3d(0.1, 0.0, top + 0.75 * tip_deflection + 0.004), 0.005,
                           Color(0.1f, 0.7f, 0.2f)});
  const Eigen::Vector3d tip(0.2, 0.0, top);
  scene.arrows.push_back(Arrow::ForForce(tip, Eigen::Vector3d(0.0, 0.0, -2.0), 0.04, 0.003));

  PointCloud cloud;
  const int m = 12;
  cloud.points.resize(m * 4, 3);
  cloud.colors.resize(m * 4, 3);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < 4; ++j) {
      const double x = 0.2 * i / (m - 1);
      cloud.points.row(i * 4 + j) << x, -0.06 - 0.01 * j, 0.012;
      cloud.colors.row(i * 4 + j) << float(i) / (m - 1), 0.2f, 1.0f - float(i) / (m - 1);
    }
  }
  cloud.point_size_px = 4.0f;
  scene.clouds.push_back(cloud);

  auto link = std::make_shared<TriangleMesh>(LoadTriangleMesh(DataDir() + "/link.obj"));
  MeshInstance finger;
  finger.mesh = link;
  // The link's axis is its +x; point it down (-z) onto the beam's tip, above the arrow.
  finger.X_WB.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  finger.X_WB.translation() = Eigen::Vector3d(0.2, 0.0, top + 0.09 + 0.07);
  scene.meshes.push_back(finger);
  return scene;
}

inline Camera MakeReferenceCamera() {
  return Camera::LookAt(Intrinsics::FromVerticalFov(320, 240, 45.0 * M_PI / 180.0),
                        Eigen::Vector3d(0.36, -0.30, 0.20), Eigen::Vector3d(0.1, 0.0, 0.05));
}

}  // namespace pliant::render::testing

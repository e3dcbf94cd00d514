#include "pliant/fem/regular_grid.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <utility>

#include "pliant/core/error.h"

namespace pliant::fem {
namespace {

void CheckGridSize(const Eigen::Vector3i& n, const char* what) {
  PLIANT_CHECK_INPUT(n.minCoeff() >= 2, core::SourceLocation{}, what, ": n = (", n.transpose(),
                     ") must have at least 2 nodes along each axis");
  PLIANT_CHECK_INPUT(static_cast<double>(n[0]) * n[1] * n[2] < 2.0e9, core::SourceLocation{}, what,
                     ": n = (", n.transpose(), ") is too large");
}

}  // namespace

std::vector<Tetra> GridTetrahedra(const Eigen::Vector3i& n) {
  CheckGridSize(n, "grid");
  const int nx = n[0] - 1, ny = n[1] - 1, nz = n[2] - 1;
  auto point = [&](int x, int y, int z) { return x + n[0] * (y + n[1] * z); };
  std::vector<Tetra> tets;
  tets.reserve(static_cast<size_t>(6) * nx * ny * nz);
  for (int i = 0; i < nx * ny * nz; ++i) {
    const int x = i % nx, y = (i / nx) % ny, z = i / (nx * ny);
    std::array<int, 8> c = {point(x, y, z),
                            point(x + 1, y, z),
                            point(x + 1, y + 1, z),
                            point(x, y + 1, z),
                            point(x, y, z + 1),
                            point(x + 1, y, z + 1),
                            point(x + 1, y + 1, z + 1),
                            point(x, y + 1, z + 1)};
    bool swapped = false;
    if (!(x & 1)) {  // mirror along x
      std::swap(c[0], c[1]);
      std::swap(c[3], c[2]);
      std::swap(c[4], c[5]);
      std::swap(c[7], c[6]);
      swapped = !swapped;
    }
    if (y & 1) {  // mirror along y
      std::swap(c[0], c[3]);
      std::swap(c[1], c[2]);
      std::swap(c[4], c[7]);
      std::swap(c[5], c[6]);
      swapped = !swapped;
    }
    if (z & 1) {  // mirror along z
      std::swap(c[0], c[4]);
      std::swap(c[1], c[5]);
      std::swap(c[2], c[6]);
      std::swap(c[3], c[7]);
      swapped = !swapped;
    }
    // A mirrored hexahedron has the opposite handedness: the second list keeps det > 0.
    if (!swapped) {
      tets.push_back({c[0], c[5], c[1], c[6]});
      tets.push_back({c[0], c[1], c[3], c[6]});
      tets.push_back({c[1], c[3], c[6], c[2]});
      tets.push_back({c[6], c[3], c[0], c[7]});
      tets.push_back({c[6], c[7], c[0], c[5]});
      tets.push_back({c[7], c[5], c[4], c[0]});
    } else {
      tets.push_back({c[0], c[5], c[6], c[1]});
      tets.push_back({c[0], c[1], c[6], c[3]});
      tets.push_back({c[1], c[3], c[2], c[6]});
      tets.push_back({c[6], c[3], c[7], c[0]});
      tets.push_back({c[6], c[7], c[5], c[0]});
      tets.push_back({c[7], c[5], c[0], c[4]});
    }
  }
  return tets;
}

TetMesh MakeRegularGridTetMesh(const Eigen::Vector3i& n, const Vec3& min, const Vec3& max) {
  CheckGridSize(n, "RegularGrid");
  PLIANT_CHECK_INPUT(((max - min).array() > 0).all(), core::SourceLocation{},
                     "RegularGrid: box min = (", min.transpose(), ") max = (", max.transpose(),
                     ") must have max > min on every axis");
  TetMesh mesh;
  const Vec3 d = (max - min).cwiseQuotient((n - Eigen::Vector3i::Ones()).cast<double>());
  mesh.points.reserve(static_cast<size_t>(n[0]) * n[1] * n[2]);
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i)
        mesh.points.push_back(min + Vec3(i * d[0], j * d[1], k * d[2]));
  mesh.tetrahedra = GridTetrahedra(n);
  return mesh;
}

TetMesh MakeCylinderGridTetMesh(const Eigen::Vector3i& n, const Vec3& center, const Vec3& axis,
                                double radius, double length) {
  CheckGridSize(n, "CylinderGrid");
  PLIANT_CHECK_INPUT(radius > 0 && length > 0, core::SourceLocation{},
                     "CylinderGrid: radius = ", radius, " and length = ", length,
                     " must be positive");
  PLIANT_CHECK_INPUT(axis.norm() > 0, core::SourceLocation{}, "CylinderGrid: axis is zero");
  // Same frame construction as SOFA, so that node positions agree.
  const Vec3 axis_z = axis.normalized();
  Vec3 axis_x = (axis_z - Vec3::UnitX()).norm() < 1e-6 ? Vec3::UnitY() : Vec3::UnitX();
  const Vec3 axis_y = axis_z.cross(axis_x).normalized();
  axis_x = axis_y.cross(axis_z).normalized();
  TetMesh mesh;
  mesh.points.reserve(static_cast<size_t>(n[0]) * n[1] * n[2]);
  for (int k = 0; k < n[2]; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        Vec3 p(i * 2 * radius / (n[0] - 1) - radius, j * 2 * radius / (n[1] - 1) - radius, 0);
        const double norm = p.norm();
        if (norm > 1e-7) p *= std::max(std::abs(p[0]), std::abs(p[1])) / norm;
        p[2] = k * length / (n[2] - 1);
        mesh.points.push_back(center + axis_x * p[0] + axis_y * p[1] + axis_z * p[2]);
      }
    }
  }
  mesh.tetrahedra = GridTetrahedra(n);
  return mesh;
}

}  // namespace pliant::fem

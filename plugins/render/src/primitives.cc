#include <array>
#include <cmath>
#include <map>

#include "primitives_internal.h"

namespace pliant::render::internal {

void CpuMesh::AddVertex(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  for (int k = 0; k < 3; ++k) positions.push_back(float(p[k]));
  for (int k = 0; k < 3; ++k) normals.push_back(float(n[k]));
}

namespace {

CpuMesh MakeIcosphere(int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<std::uint32_t, 3>> f = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> midpoints;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const auto index = std::uint32_t(v.size() - 1);
      midpoints.emplace(key, index);
      return index;
    };
    std::vector<std::array<std::uint32_t, 3>> next;
    for (const auto& tri : f) {
      const std::uint32_t ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
                          ca = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], ab, ca});
      next.push_back({tri[1], bc, ab});
      next.push_back({tri[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = std::move(next);
  }
  CpuMesh mesh;
  for (const auto& p : v) mesh.AddVertex(p, p);
  for (const auto& tri : f) mesh.indices.insert(mesh.indices.end(), tri.begin(), tri.end());
  return mesh;
}

}  // namespace

const CpuMesh& UnitSphere() {
  static const CpuMesh sphere = MakeIcosphere(3);
  return sphere;
}

CpuMesh ArrowAlongZ(double length, double shaft_radius) {
  constexpr int kSegments = 24;
  const double head_length = std::min(6.0 * shaft_radius, 0.4 * length);
  const double head_radius = 2.0 * shaft_radius;
  const double shaft_end = length - head_length;
  CpuMesh m;
  auto ring = [](int k) {
    const double a = 2.0 * M_PI * k / kSegments;
    return Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
  };
  auto quad = [&m](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
    m.indices.insert(m.indices.end(), {a, b, c, a, c, d});
  };
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  // Shaft side.
  for (int k = 0; k <= kSegments; ++k) {
    const Eigen::Vector3d r = ring(k);
    m.AddVertex(shaft_radius * r, r);
    m.AddVertex(shaft_radius * r + shaft_end * z, r);
  }
  for (int k = 0; k < kSegments; ++k) quad(2 * k, 2 * k + 2, 2 * k + 3, 2 * k + 1);
  // Tail cap (normal -z) and the annulus under the head (normal -z).
  auto disc = [&](double z_at, double inner, double outer) {
    const auto base = std::uint32_t(m.vertex_count());
    for (int k = 0; k <= kSegments; ++k) {
      const Eigen::Vector3d r = ring(k);
      m.AddVertex(inner * r + z_at * z, -z);
      m.AddVertex(outer * r + z_at * z, -z);
    }
    for (int k = 0; k < kSegments; ++k) {
      const std::uint32_t a = base + 2 * k;
      quad(a, a + 1, a + 3, a + 2);
    }
  };
  disc(0.0, 0.0, shaft_radius);
  disc(shaft_end, shaft_radius, head_radius);
  // Cone: normal of a cone of radius R and height h is proportional to (h * radial, R).
  const auto base = std::uint32_t(m.vertex_count());
  for (int k = 0; k <= kSegments; ++k) {
    const Eigen::Vector3d r = ring(k);
    const Eigen::Vector3d n = (head_length * r + head_radius * z).normalized();
    m.AddVertex(head_radius * r + shaft_end * z, n);
    m.AddVertex(length * z, n);
  }
  for (int k = 0; k < kSegments; ++k) {
    const std::uint32_t a = base + 2 * k;
    m.indices.insert(m.indices.end(), {a, a + 2, a + 1});
  }
  return m;
}

CpuMesh PlaneMesh(const SupportPlane& plane) {
  const Eigen::Vector3d n = plane.normal_W.normalized();
  const Eigen::Vector3d ref =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d a = (ref - ref.dot(n) * n).normalized();  // in-plane, along ref
  const Eigen::Vector3d b = n.cross(a);
  const int cells = std::max(1, int(std::ceil(2.0 * plane.half_size / plane.cell_size - 1e-9)));
  const double step = 2.0 * plane.half_size / cells;
  CpuMesh m;
  for (int i = 0; i < cells; ++i) {
    for (int j = 0; j < cells; ++j) {
      const Color& c = (i + j) % 2 == 0 ? plane.color_a : plane.color_b;
      const auto base = std::uint32_t(m.vertex_count());
      for (int corner = 0; corner < 4; ++corner) {
        const int di = (corner == 1 || corner == 2) ? 1 : 0;
        const int dj = corner >= 2 ? 1 : 0;
        const double s = -plane.half_size + (i + di) * step;
        const double t = -plane.half_size + (j + dj) * step;
        m.AddVertex(plane.point_W + s * a + t * b, n);
        m.colors.insert(m.colors.end(), {c[0], c[1], c[2]});
      }
      m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    }
  }
  return m;
}

CpuMesh SurfaceMesh(const TriangleSurface& surface) {
  CpuMesh m;
  const Vertices& v = surface.vertices();
  const Vertices& n = surface.normals();
  m.positions.reserve(v.size());
  m.normals.reserve(v.size());
  for (Eigen::Index i = 0; i < v.rows(); ++i) m.AddVertex(v.row(i), n.row(i));
  const Triangles& f = surface.triangles();
  m.indices.reserve(f.size());
  for (Eigen::Index t = 0; t < f.rows(); ++t) {
    for (int k = 0; k < 3; ++k) m.indices.push_back(std::uint32_t(f(t, k)));
  }
  if (surface.coloring()) {
    const Eigen::VectorXd& s = surface.coloring()->values;
    m.scalars.assign(s.data(), s.data() + s.size());
  }
  return m;
}

CpuMesh RigidMesh(const TriangleMesh& mesh) {
  CpuMesh m;
  const bool has_normals = mesh.normals_B.rows() == mesh.vertices_B.rows();
  const Vertices normals =
      has_normals ? mesh.normals_B : ComputeVertexNormals(mesh.vertices_B, mesh.triangles);
  for (Eigen::Index i = 0; i < mesh.vertices_B.rows(); ++i) {
    m.AddVertex(mesh.vertices_B.row(i), normals.row(i));
  }
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) m.indices.push_back(std::uint32_t(mesh.triangles(t, k)));
  }
  return m;
}

CpuMesh CloudMesh(const PointCloud& cloud) {
  CpuMesh m;
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
    m.AddVertex(cloud.points.row(i), Eigen::Vector3d::UnitZ());
  }
  for (Eigen::Index i = 0; i < cloud.colors.rows(); ++i) {
    for (int k = 0; k < 3; ++k) m.colors.push_back(cloud.colors(i, k));
  }
  return m;
}

}  // namespace pliant::render::internal

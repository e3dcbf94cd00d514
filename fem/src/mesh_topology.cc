#include "pliant/fem/mesh_topology.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "pliant/core/error.h"

namespace pliant::fem {
namespace {

// Faces opposite vertex i, counter-clockwise seen from outside for a positive tetrahedron.
constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

struct FaceKey {
  std::array<int, 3> v;  // sorted
  bool operator==(const FaceKey& o) const { return v == o.v; }
};
struct FaceKeyHash {
  size_t operator()(const FaceKey& k) const {
    size_t h = static_cast<size_t>(k.v[0]) * 73856093u;
    h ^= static_cast<size_t>(k.v[1]) * 19349663u + (h << 6) + (h >> 2);
    h ^= static_cast<size_t>(k.v[2]) * 83492791u + (h << 6) + (h >> 2);
    return h;
  }
};

// True when b is a cyclic rotation of a (same orientation).
bool SameCycle(const Triangle& a, const Triangle& b) {
  for (int s = 0; s < 3; ++s) {
    if (a[0] == b[s] && a[1] == b[(s + 1) % 3] && a[2] == b[(s + 2) % 3]) return true;
  }
  return false;
}

}  // namespace

Triangle TetFace(const Tetra& tet, int i) {
  PLIANT_ASSERT(i >= 0 && i < 4, "face index ", i);
  return {tet[kFaces[i][0]], tet[kFaces[i][1]], tet[kFaces[i][2]]};
}

BoundarySurface ExtractBoundary(const TetMesh& mesh) {
  struct Use {
    int tet;
    int face;
    int count;
  };
  std::unordered_map<FaceKey, Use, FaceKeyHash> faces;
  faces.reserve(mesh.tetrahedra.size() * 3);
  for (int t = 0; t < static_cast<int>(mesh.tetrahedra.size()); ++t) {
    for (int f = 0; f < 4; ++f) {
      const Triangle tri = TetFace(mesh.tetrahedra[t], f);
      FaceKey key{tri};
      std::sort(key.v.begin(), key.v.end());
      auto [it, inserted] = faces.try_emplace(key, Use{t, f, 1});
      if (inserted) continue;
      Use& use = it->second;
      PLIANT_CHECK_INPUT(use.count < 2, core::SourceLocation{}, "face (", key.v[0], ", ", key.v[1],
                         ", ", key.v[2], ") is shared by more than two tetrahedra (", use.tet, ", ",
                         t, " and another): the mesh is not a manifold");
      const Triangle other = TetFace(mesh.tetrahedra[use.tet], use.face);
      PLIANT_CHECK_INPUT(!SameCycle(tri, other), core::SourceLocation{}, "tetrahedra ", use.tet,
                         " and ", t, " share face (", key.v[0], ", ", key.v[1], ", ", key.v[2],
                         ") with the same orientation: one of them is inverted");
      use.count = 2;
    }
  }
  std::vector<std::pair<int, int>> boundary;  // (tet, face)
  for (const auto& [key, use] : faces) {
    if (use.count == 1) boundary.emplace_back(use.tet, use.face);
  }
  std::sort(boundary.begin(), boundary.end());
  BoundarySurface out;
  out.triangles.reserve(boundary.size());
  out.tetrahedron.reserve(boundary.size());
  out.face.reserve(boundary.size());
  for (const auto& [t, f] : boundary) {
    out.triangles.push_back(TetFace(mesh.tetrahedra[t], f));
    out.tetrahedron.push_back(t);
    out.face.push_back(f);
  }
  return out;
}

std::vector<Triangle> SurfaceTriangles(const TetMesh& mesh) {
  return mesh.quadratic() ? mesh.triangles : ExtractBoundary(mesh).triangles;
}

std::vector<int> BoundaryVertices(const std::vector<Triangle>& triangles) {
  std::vector<int> v;
  v.reserve(triangles.size() * 3);
  for (const Triangle& t : triangles) v.insert(v.end(), t.begin(), t.end());
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

std::vector<Vec3> FaceNormals(const std::vector<Vec3>& points,
                              const std::vector<Triangle>& triangles) {
  std::vector<Vec3> n(triangles.size(), Vec3::Zero());
  for (size_t i = 0; i < triangles.size(); ++i) {
    const Triangle& t = triangles[i];
    const Vec3 c = (points[t[1]] - points[t[0]]).cross(points[t[2]] - points[t[0]]);
    const double len = c.norm();
    if (len > 0.0) n[i] = c / len;
  }
  return n;
}

std::vector<Vec3> VertexNormals(const std::vector<Vec3>& points,
                                const std::vector<Triangle>& triangles) {
  std::vector<Vec3> n(points.size(), Vec3::Zero());
  const std::vector<Vec3> face = FaceNormals(points, triangles);
  for (size_t i = 0; i < triangles.size(); ++i) {
    const Triangle& t = triangles[i];
    for (int k = 0; k < 3; ++k) {
      const Vec3 e1 = points[t[(k + 1) % 3]] - points[t[k]];
      const Vec3 e2 = points[t[(k + 2) % 3]] - points[t[k]];
      // atan2 form: accurate for angles near 0 and pi, unlike acos of a dot product.
      const double angle = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
      n[t[k]] += angle * face[i];
    }
  }
  for (Vec3& v : n) {
    const double len = v.norm();
    if (len > 0.0) v /= len;
  }
  return n;
}

double SignedVolume(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3) {
  return (p1 - p0).dot((p2 - p0).cross(p3 - p0)) / 6.0;
}

double SignedVolume(const TetMesh& mesh, int tet) {
  const Tetra& t = mesh.tetrahedra[tet];
  return SignedVolume(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]);
}

std::vector<double> TetVolumes(const TetMesh& mesh) {
  std::vector<double> v(mesh.tetrahedra.size());
  for (size_t t = 0; t < v.size(); ++t) v[t] = SignedVolume(mesh, static_cast<int>(t));
  return v;
}

double TetQuality(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3) {
  const double v = SignedVolume(p0, p1, p2, p3);
  const double sum_l2 = (p1 - p0).squaredNorm() + (p2 - p0).squaredNorm() +
                        (p3 - p0).squaredNorm() + (p2 - p1).squaredNorm() +
                        (p3 - p1).squaredNorm() + (p3 - p2).squaredNorm();
  if (sum_l2 == 0.0) return 0.0;
  const double q = 12.0 * std::cbrt(9.0 * v * v) / sum_l2;  // (3|V|)^(2/3) = cbrt(9 V^2)
  return v < 0.0 ? -q : q;
}

double TetQuality(const TetMesh& mesh, int tet) {
  const Tetra& t = mesh.tetrahedra[tet];
  return TetQuality(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]);
}

MeshQualityStats ComputeQualityStats(const TetMesh& mesh) {
  MeshQualityStats s;
  s.num_tetrahedra = static_cast<int>(mesh.tetrahedra.size());
  if (s.num_tetrahedra == 0) return s;
  s.min_volume = std::numeric_limits<double>::infinity();
  s.max_volume = -std::numeric_limits<double>::infinity();
  s.min_quality = std::numeric_limits<double>::infinity();
  double sum_q = 0.0;
  for (int t = 0; t < s.num_tetrahedra; ++t) {
    const double v = SignedVolume(mesh, t);
    const double q = TetQuality(mesh, t);
    if (v < 0.0) ++s.num_inverted;
    s.total_volume += v;
    s.min_volume = std::min(s.min_volume, v);
    s.max_volume = std::max(s.max_volume, v);
    if (q < s.min_quality) {
      s.min_quality = q;
      s.worst_tetrahedron = t;
    }
    sum_q += q;
  }
  s.mean_quality = sum_q / s.num_tetrahedra;
  return s;
}

}  // namespace pliant::fem

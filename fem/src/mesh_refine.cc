#include "pliant/fem/mesh_refine.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>

#include "pliant/core/error.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

class Midpoints {
 public:
  explicit Midpoints(TetMesh* mesh) : mesh_(mesh) {}
  int operator()(int a, int b) {
    const std::pair<int, int> key{std::min(a, b), std::max(a, b)};
    auto [it, inserted] = index_.try_emplace(key, static_cast<int>(mesh_->points.size()));
    if (inserted) mesh_->points.push_back(0.5 * (mesh_->points[a] + mesh_->points[b]));
    return it->second;
  }

 private:
  TetMesh* mesh_;
  std::map<std::pair<int, int>, int> index_;
};

Tetra Positive(const TetMesh& mesh, Tetra t) {
  if (SignedVolume(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]) < 0)
    std::swap(t[2], t[3]);
  return t;
}

void ContinueTags(const TetMesh& in, TetMesh* out) {
  if (in.node_tags.empty()) return;
  out->node_tags = in.node_tags;
  long next = *std::max_element(in.node_tags.begin(), in.node_tags.end());
  while (out->node_tags.size() < out->points.size()) out->node_tags.push_back(++next);
}

TetMesh SubdivideOnce(const TetMesh& in) {
  TetMesh out;
  out.points = in.points;
  out.tetrahedra.reserve(8 * in.tetrahedra.size());
  Midpoints mid(&out);
  for (const Tetra& t : in.tetrahedra) {
    const int v0 = t[0], v1 = t[1], v2 = t[2], v3 = t[3];
    const int m01 = mid(v0, v1), m02 = mid(v0, v2), m03 = mid(v0, v3), m12 = mid(v1, v2),
              m13 = mid(v1, v3), m23 = mid(v2, v3);
    // Corners: each a half-size copy of the parent at one vertex, same orientation.
    out.tetrahedra.push_back({v0, m01, m02, m03});
    out.tetrahedra.push_back({m01, v1, m12, m13});
    out.tetrahedra.push_back({m02, m12, v2, m23});
    out.tetrahedra.push_back({m03, m13, m23, v3});
    // The octahedron: the three diagonals join opposite midpoints; the shortest gives the
    // best-shaped four (the same choice for any vertex order, so a face shared by two
    // tetrahedra is split the same way from both sides: faces are split by their midpoints
    // only, the diagonal is interior).
    const std::array<std::array<int, 2>, 3> diagonals = {{{m01, m23}, {m02, m13}, {m03, m12}}};
    int best = 0;
    double best_length = HUGE_VAL;
    for (int d = 0; d < 3; ++d) {
      const double len =
          (out.points[diagonals[d][0]] - out.points[diagonals[d][1]]).squaredNorm();
      if (len < best_length) best_length = len, best = d;
    }
    const int a = diagonals[best][0], b = diagonals[best][1];
    const auto& p = diagonals[(best + 1) % 3];
    const auto& q = diagonals[(best + 2) % 3];
    // The equator around a-b in cyclic order: p0, q0, p1, q1 (opposite points alternate).
    const std::array<int, 4> ring = {p[0], q[0], p[1], q[1]};
    for (int i = 0; i < 4; ++i)
      out.tetrahedra.push_back(Positive(out, {a, b, ring[i], ring[(i + 1) % 4]}));
  }
  for (const Triangle& f : in.triangles) {
    const int m01 = mid(f[0], f[1]), m12 = mid(f[1], f[2]), m20 = mid(f[2], f[0]);
    out.triangles.insert(out.triangles.end(),
                         {{f[0], m01, m20}, {m01, f[1], m12}, {m20, m12, f[2]}, {m01, m12, m20}});
  }
  ContinueTags(in, &out);
  return out;
}

}  // namespace

TetMesh QuadraticTetMesh(const TetMesh& mesh) {
  PLIANT_CHECK_INPUT(!mesh.quadratic(), core::SourceLocation{},
                     "QuadraticTetMesh: the mesh is quadratic already");
  TetMesh out;
  out.points = mesh.points;
  out.tetrahedra = mesh.tetrahedra;
  out.edge_nodes.reserve(mesh.tetrahedra.size());
  Midpoints mid(&out);
  for (const Tetra& t : mesh.tetrahedra) {
    TetraEdges e;
    // The same insertion order as SubdivideOnce: the same midpoint indices.
    for (int k = 0; k < 6; ++k) e[k] = mid(t[kTetEdges[k][0]], t[kTetEdges[k][1]]);
    out.edge_nodes.push_back(e);
  }
  const std::vector<Triangle> surface = ExtractBoundary(mesh).triangles;
  out.triangles.reserve(4 * surface.size());
  for (const Triangle& f : surface) {
    // Boundary edges are tetrahedron edges: no new point.
    const int m01 = mid(f[0], f[1]), m12 = mid(f[1], f[2]), m20 = mid(f[2], f[0]);
    out.triangles.insert(out.triangles.end(),
                         {{f[0], m01, m20}, {m01, f[1], m12}, {m20, m12, f[2]}, {m01, m12, m20}});
  }
  ContinueTags(mesh, &out);
  return out;
}

TetMesh SubdivideTetMesh(const TetMesh& mesh, int levels) {
  PLIANT_ASSERT(levels >= 0, "SubdivideTetMesh: levels must be >= 0");
  TetMesh out = mesh;
  for (int l = 0; l < levels; ++l) out = SubdivideOnce(out);
  return out;
}

}  // namespace pliant::fem

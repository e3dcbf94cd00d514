// Helpers shared by the fem tests.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <functional>
#include <map>
#include <vector>

#include "pliant/fem/boundary_conditions.h"
#include "pliant/fem/tet_mesh.h"
#include "pliant/fem/tetrahedron_fem.h"

namespace pliant::fem::testing {

/// An isotropic material (E in Pa) for the given method.
inline TetFemParameters Material(FemMethod method, double young = 1e5, double nu = 0.3) {
  TetFemParameters p;
  p.young_modulus = young;
  p.poisson_ratio = nu;
  p.method = method;
  return p;
}

/// The mid-edge node of each edge (a, b), a < b, of a quadratic mesh.
inline std::map<std::pair<int, int>, int> MidEdgeNodeMap(const TetMesh& quadratic) {
  std::map<std::pair<int, int>, int> mid;
  for (std::size_t e = 0; e < quadratic.edge_nodes.size(); ++e)
    for (int k = 0; k < 6; ++k) {
      const int a = quadratic.tetrahedra[e][kTetEdges[k][0]];
      const int b = quadratic.tetrahedra[e][kTetEdges[k][1]];
      mid[{std::min(a, b), std::max(a, b)}] = quadratic.edge_nodes[e][k];
    }
  return mid;
}

/// Consistent nodal loads of a uniform traction t (force per area) on the boundary faces whose
/// three corners satisfy `on_face`: each triangle of area A gives A t / 3 to each vertex, which is
/// exact for linear triangles; on a quadratic mesh A t / 3 to each of its mid-edge nodes and
/// nothing to the corners, exact for 6-node triangles with straight edges.
inline std::vector<PointForce> TractionLoads(const TetMesh& mesh,
                                             const std::function<bool(const Vec3&)>& on_face,
                                             const Vec3& traction) {
  std::map<std::array<int, 3>, int> faces;
  for (const Tetra& t : mesh.tetrahedra) {
    for (int skip = 0; skip < 4; ++skip) {
      std::array<int, 3> f;
      int k = 0;
      for (int a = 0; a < 4; ++a)
        if (a != skip) f[k++] = t[a];
      std::sort(f.begin(), f.end());
      ++faces[f];
    }
  }
  std::map<int, Vec3> load;
  std::map<std::pair<int, int>, int> mid;
  for (const auto& [f, count] : faces) {
    if (count != 1) continue;
    if (!on_face(mesh.points[f[0]]) || !on_face(mesh.points[f[1]]) || !on_face(mesh.points[f[2]]))
      continue;
    const double area =
        0.5 *
        (mesh.points[f[1]] - mesh.points[f[0]]).cross(mesh.points[f[2]] - mesh.points[f[0]]).norm();
    std::array<int, 3> targets = f;
    if (mesh.quadratic()) {
      if (mid.empty()) mid = MidEdgeNodeMap(mesh);
      targets = {mid.at({f[0], f[1]}), mid.at({f[1], f[2]}), mid.at({f[0], f[2]})};
    }
    for (int a : targets) {
      auto [it, inserted] = load.try_emplace(a, Vec3::Zero());
      it->second += area / 3 * traction;
    }
  }
  std::vector<PointForce> out;
  for (const auto& [node, f] : load) out.push_back({node, f});
  return out;
}

}  // namespace pliant::fem::testing

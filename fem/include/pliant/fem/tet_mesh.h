// A volumetric tetrahedral mesh: the data every mesh loader and generator produces and every
// FEM component consumes. Plain data, no behaviour beyond validation helpers elsewhere.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

namespace pliant::fem {

using Vec3 = Eigen::Vector3d;
using Tetra = std::array<int, 4>;     ///< vertex indices, positively oriented (det > 0)
using Triangle = std::array<int, 3>;  ///< vertex indices, counter-clockwise seen from outside
/// Mid-edge node indices of a quadratic (10-node) tetrahedron, edges in the order of
/// kTetEdges: (0 1) (0 2) (0 3) (1 2) (1 3) (2 3) of its corners.
using TetraEdges = std::array<int, 6>;
inline constexpr int kTetEdges[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};

/// #V points, #T tetrahedra and optional surface triangles, in one consistent index space.
struct TetMesh {
  std::vector<Vec3> points;              ///< #V rest positions (m)
  std::vector<Tetra> tetrahedra;         ///< #T, indices into points
  std::vector<Triangle> triangles;       ///< surface triangles given by the source (may be empty)
  std::vector<long> node_tags;           ///< #V tags from the source file (empty: 1..#V implied)
  /// Quadratic tetrahedra: #T mid-edge nodes, one TetraEdges per tetrahedron (whose corners
  /// are `tetrahedra`); empty for linear tetrahedra. See QuadraticTetMesh (mesh_refine.h).
  std::vector<TetraEdges> edge_nodes;
  bool quadratic() const { return !edge_nodes.empty(); }
};

}  // namespace pliant::fem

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

/// #V points, #T tetrahedra and optional surface triangles, in one consistent index space.
struct TetMesh {
  std::vector<Vec3> points;              ///< #V rest positions (m)
  std::vector<Tetra> tetrahedra;         ///< #T, indices into points
  std::vector<Triangle> triangles;       ///< surface triangles given by the source (may be empty)
  std::vector<long> node_tags;           ///< #V tags from the source file (empty: 1..#V implied)
};

}  // namespace pliant::fem

// Structured grids cut into tetrahedra, node for node as SOFA's RegularGridTopology /
// CylinderGridTopology followed by Hexa2TetraTopologicalMapping with swapping = true.
//
// Node (i, j, k) of an nx x ny x nz grid has index i + nx * (j + ny * k). Hexahedron (x, y, z)
// has index x + (nx-1) * (y + (ny-1) * z) and corners, in SOFA's order,
//   c = (p(x,y,z), p(x+1,y,z), p(x+1,y+1,z), p(x,y+1,z), p(x,y,z+1), ..., p(x,y+1,z+1)).
// With swapping, the corners are mirrored along x when x is even, along y when y is odd and
// along z when z is odd, so that neighbouring hexahedra share their diagonal cuts (a
// conforming mesh); each hexahedron gives 6 tetrahedra, in SOFA's order, all with positive
// orientation. Reproducing the order exactly lets a simulation be compared with SOFA's state.
#pragma once

#include <Eigen/Core>

#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

/// Regular grid with n = (nx, ny, nz) nodes (each >= 2) spanning the box [min, max].
/// Throws core::InputError for n < 2 or an empty box. Units are those of min/max.
TetMesh MakeRegularGridTetMesh(const Eigen::Vector3i& n, const Vec3& min, const Vec3& max);

/// SOFA's CylinderGridTopology: a square grid of (nx, ny) nodes mapped onto the disc of the given
/// radius (each square ring scaled onto a circle), extruded over `length` along `axis` with nz
/// nodes, starting at `center`. Throws core::InputError for bad sizes.
TetMesh MakeCylinderGridTetMesh(const Eigen::Vector3i& n, const Vec3& center, const Vec3& axis,
                                double radius, double length);

/// The 6-tetrahedra cut of SOFA's Hexa2TetraTopologicalMapping (swapping = true) of the grid of
/// n nodes, independent of where the nodes are. 6 (nx-1)(ny-1)(nz-1) tetrahedra.
std::vector<Tetra> GridTetrahedra(const Eigen::Vector3i& n);

}  // namespace pliant::fem

// Diagonal (lumped) masses of a tetrahedral mesh. One value per node (kg); the 3N mass
// vector repeats it for x, y, z (ExpandToDofs).
#pragma once

#include <Eigen/Core>

#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

/// SOFA's DiagonalMass with massDensity on a tetrahedral topology: each tetrahedron gives
/// density * volume / 4 to each of its vertices. density in kg/m^3. Throws core::InputError for
/// a non-positive density. #V values. For a quadratic mesh, the diagonal of the 10-node
/// element's consistent mass scaled to the element's mass (HRZ lumping [Hinton, Rock &
/// Zienkiewicz 1976]): 1/36 of it at each corner and 4/27 at each mid-edge node (the row sums
/// of the consistent mass would give the corners negative masses).
Eigen::VectorXd LumpedMassFromDensity(const TetMesh& mesh, double density);

/// SOFA's UniformMass with totalMass: every node gets total_mass / #V (kg).
Eigen::VectorXd UniformNodeMasses(int num_nodes, double total_mass);

/// #V node masses -> 3N diagonal of the mass matrix.
Eigen::VectorXd ExpandToDofs(const Eigen::VectorXd& node_values);

}  // namespace pliant::fem

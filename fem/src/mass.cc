#include "pliant/fem/mass.h"

#include <Eigen/Dense>

#include "pliant/core/error.h"

namespace pliant::fem {

Eigen::VectorXd LumpedMassFromDensity(const TetMesh& mesh, double density) {
  PLIANT_CHECK_INPUT(density > 0, core::SourceLocation{}, "DiagonalMass: massDensity = ", density,
                     " must be positive");
  Eigen::VectorXd m = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(mesh.points.size()));
  const bool quadratic = mesh.quadratic();
  for (std::size_t e = 0; e < mesh.tetrahedra.size(); ++e) {
    const Tetra& t = mesh.tetrahedra[e];
    const Vec3& p0 = mesh.points[t[0]];
    const double volume =
        std::abs(
            (mesh.points[t[1]] - p0).dot((mesh.points[t[2]] - p0).cross(mesh.points[t[3]] - p0))) /
        6;
    if (!quadratic) {
      for (int a = 0; a < 4; ++a) m[t[a]] += density * volume / 4;
      continue;
    }
    // The consistent mass diagonal of a straight-edged 10-node tetrahedron is rho V (6, ..., 6,
    // 32, ..., 32) / 420 (corners, then edges); scaled to sum to rho V: 1/36 and 4/27.
    for (int a = 0; a < 4; ++a) m[t[a]] += density * volume / 36;
    for (int a : mesh.edge_nodes[e]) m[a] += density * volume * 4 / 27;
  }
  return m;
}

Eigen::VectorXd UniformNodeMasses(int num_nodes, double total_mass) {
  PLIANT_CHECK_INPUT(num_nodes > 0 && total_mass > 0, core::SourceLocation{},
                     "UniformMass: totalMass = ", total_mass, " must be positive (", num_nodes,
                     " nodes)");
  return Eigen::VectorXd::Constant(num_nodes, total_mass / num_nodes);
}

Eigen::VectorXd ExpandToDofs(const Eigen::VectorXd& node_values) {
  Eigen::VectorXd d(3 * node_values.size());
  for (Eigen::Index i = 0; i < node_values.size(); ++i)
    d.segment<3>(3 * i).setConstant(node_values[i]);
  return d;
}

}  // namespace pliant::fem

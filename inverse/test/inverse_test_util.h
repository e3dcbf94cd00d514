// Shared by the inverse tests: a small soft block held at its base, with actuator and effector
// rows on its surface.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "pliant/fem/mass.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"
#include "pliant/inverse/compliance.h"
#include "pliant/inverse/constraint_rows.h"

namespace pliant::inverse::testing {

/// A 4 x 4 x 7-node block (4 cm x 4 cm x 10 cm, E = 7489 Pa, nu = 0.3, svd), base z = 0 fixed,
/// no gravity. Three actuators push inwards on the side faces near the top, the top corners are
/// the effectors (x, y, z rows).
struct Block {
  fem::TetMesh mesh;
  std::unique_ptr<fem::SoftBody> body;
  ConstraintRows actuators, effectors;
  std::vector<int> effector_nodes;
  int nx = 4, ny = 4, nz = 7;
  int Node(int i, int j, int k) const { return i + nx * (j + ny * k); }

  Block(double young = 7489, double poisson = 0.3) {
    mesh = fem::MakeRegularGridTetMesh({nx, ny, nz}, fem::Vec3(0, 0, 0), fem::Vec3(0.04, 0.04, 0.1));
    fem::TetFemParameters p;
    p.young_modulus = young;
    p.poisson_ratio = poisson;
    p.method = fem::FemMethod::kSvd;
    body = std::make_unique<fem::SoftBody>(mesh, p, fem::LumpedMassFromDensity(mesh, 1000));
    std::vector<int> base;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) base.push_back(Node(i, j, 0));
    body->SetFixedNodes(base);
    body->SetGravity(fem::Vec3::Zero(), false);
    const auto boundary = fem::ExtractBoundary(mesh).triangles;
    for (int node : {Node(0, 1, 5), Node(3, 2, 5), Node(1, 3, 6)}) {
      actuators.rows.push_back(
          VertexRow(node, -OutwardVertexNormal(mesh.points, boundary, node)));
    }
    effector_nodes = {Node(0, 0, 6), Node(3, 3, 6), Node(3, 0, 4)};
    for (int node : effector_nodes)
      for (int a = 0; a < 3; ++a) effectors.rows.push_back(VertexRow(node, fem::Vec3::Unit(a)));
  }

  /// Equilibrium under actuator forces lambda (Newton from x, tight tolerances).
  fem::NewtonReport Equilibrium(const Eigen::VectorXd& lambda, fem::SoftBodyState& state) {
    std::vector<fem::PointForce> loads;
    for (int i = 0; i < actuators.size(); ++i) actuators.rows[i].AppendForces(lambda[i], loads);
    body->SetPointForces(loads);
    if (lambda.isZero(0)) {  // no load at all: the rest shape (Newton's relative test has no scale)
      state = body->RestState();
      return {fem::NewtonStatus::kConverged};
    }
    fem::StaticNewtonOptions o;
    o.force_tolerance = 1e-11;
    o.displacement_tolerance = 1e-12;
    o.max_iterations = 50;
    fem::StaticNewtonSolver newton(*body, o);
    return newton.Solve(state);
  }
};

}  // namespace pliant::inverse::testing

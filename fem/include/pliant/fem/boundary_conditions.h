// Boundary conditions on the nodes of a soft body: fixed nodes, box selection (SOFA's BoxROI),
// constant point forces, and a rigid frictionless unilateral penalty plane (the table).
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

/// Indices of the points inside the closed box [min, max] (SOFA's BoxROI), increasing.
/// Throws core::InputError if min > max on an axis.
std::vector<int> SelectNodesInBox(std::span<const Vec3> points, const Vec3& min, const Vec3& max);

/// A constant force (N) applied at one node.
struct PointForce {
  int node = 0;
  Vec3 force = Vec3::Zero();
};

/// The half-space {p : normal . p >= offset} is free; a node below the plane at depth
/// d = offset - normal . p > 0 is pushed out with f = stiffness d normal (N), unilateral (never
/// pulls) and frictionless (normal only). Tangent: K = stiffness n n^T on nodes in contact.
/// At equilibrium the depth is about load / (stiffness * nodes in contact).
struct PenaltyPlane {
  Vec3 normal = Vec3::UnitZ();  ///< unit outward normal of the table (normalised on use)
  double offset = 0;            ///< plane: normal . p = offset (m)
  double stiffness = 1e4;       ///< penalty stiffness per node (N/m)
};

/// f += contact forces at positions x (3N). Returns the total contact force (N).
Vec3 AddPlaneForce(const PenaltyPlane& plane, const Eigen::VectorXd& x, Eigen::VectorXd& f);
/// Largest penetration depth (m), 0 if no node is below the plane.
double MaxPenetration(const PenaltyPlane& plane, const Eigen::VectorXd& x);

}  // namespace pliant::fem

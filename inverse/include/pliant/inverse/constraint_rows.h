// Constraint rows of the inverse problem [Ficuciello et al., "FEM-based Deformation Control for
// Dexterous Manipulation of 3D Soft Objects", IROS 2018, Sec. III; Coevoet et al., "Software
// toolkit for modeling, simulation and control of soft robots", Adv. Robotics 2017].
//
// A row is a scalar, linear measure of the positions x (3N, node-major, m):
//   h(x) = d . p(x),   p(x) = sum_k w_k x_{n_k}
// a point of the mesh (a vertex, w = 1, or a point of a triangle by barycentric coordinates
// w_0 + w_1 + w_2 = 1) projected on a unit direction d. Its Jacobian H = dh/dx is the 1 x 3N
// row with d w_k in the three columns of node n_k; a force lambda (N) along the row acts on
// the body as the nodal forces H^T lambda (lambda d w_k on node n_k). Actuators give one row
// each (d = the force direction); an effector point gives one row per selected world axis.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "pliant/fem/boundary_conditions.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::inverse {

using Vec3 = Eigen::Vector3d;

struct ConstraintRow {
  std::vector<int> nodes;       ///< 1..3 node indices
  std::vector<double> weights;  ///< same size, the barycentric weights (sum 1)
  Vec3 direction = Vec3::UnitX();  ///< unit

  /// p(x) (m).
  Vec3 Point(const Eigen::VectorXd& x) const;
  /// h(x) = d . p(x) (m).
  double Evaluate(const Eigen::VectorXd& x) const;
  /// f += lambda H^T (3N).
  void AddTransposeTimes(double lambda, Eigen::VectorXd& f) const;
  /// Appends the nodal forces lambda d w_k on n_k (N).
  void AppendForces(double lambda, std::vector<fem::PointForce>& out) const;
};

/// A set of rows: H is rows.size() x 3N.
struct ConstraintRows {
  std::vector<ConstraintRow> rows;

  int size() const { return static_cast<int>(rows.size()); }
  /// H x (m), one value per row.
  Eigen::VectorXd Evaluate(const Eigen::VectorXd& x) const;
  /// The dense 3N x size() matrix H^T (for the multi-right-hand-side compliance solve).
  Eigen::MatrixXd TransposeDense(int num_dofs) const;
  /// f += H^T lambda.
  void AddTransposeTimes(const Eigen::VectorXd& lambda, Eigen::VectorXd& f) const;
};

/// The row of a vertex: p = x_node, along `direction` (normalised here; must be non-zero).
ConstraintRow VertexRow(int node, const Vec3& direction);
/// The row of a point inside triangle (a, b, c) with barycentric weights (sum 1).
ConstraintRow TriangleRow(const fem::Triangle& triangle, const Vec3& barycentric,
                          const Vec3& direction);

/// Unit outward normal of the boundary surface at a vertex: the angle-weighted mean of the
/// normals of the boundary triangles around it [Thürmer & Wüthrich 1998] (fem::VertexNormals).
/// Zero when the vertex is on no boundary triangle.
Vec3 OutwardVertexNormal(const std::vector<Vec3>& points,
                         const std::vector<fem::Triangle>& boundary, int node);

/// The unit normal (p1 - p0) x (p2 - p0) of `triangle` oriented outwards: if the same three
/// vertices form a boundary triangle, its outward normal; zero if they do not.
Vec3 OutwardTriangleNormal(const std::vector<Vec3>& points,
                           const std::vector<fem::Triangle>& boundary,
                           const fem::Triangle& triangle);

}  // namespace pliant::inverse

#include "pliant/inverse/constraint_rows.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "pliant/core/error.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::inverse {

Vec3 ConstraintRow::Point(const Eigen::VectorXd& x) const {
  Vec3 p = Vec3::Zero();
  for (size_t k = 0; k < nodes.size(); ++k) p += weights[k] * x.segment<3>(3 * nodes[k]);
  return p;
}

double ConstraintRow::Evaluate(const Eigen::VectorXd& x) const { return direction.dot(Point(x)); }

void ConstraintRow::AddTransposeTimes(double lambda, Eigen::VectorXd& f) const {
  for (size_t k = 0; k < nodes.size(); ++k)
    f.segment<3>(3 * nodes[k]) += lambda * weights[k] * direction;
}

void ConstraintRow::AppendForces(double lambda, std::vector<fem::PointForce>& out) const {
  for (size_t k = 0; k < nodes.size(); ++k)
    out.push_back({nodes[k], lambda * weights[k] * direction});
}

Eigen::VectorXd ConstraintRows::Evaluate(const Eigen::VectorXd& x) const {
  Eigen::VectorXd h(size());
  for (int i = 0; i < size(); ++i) h[i] = rows[i].Evaluate(x);
  return h;
}

Eigen::MatrixXd ConstraintRows::TransposeDense(int num_dofs) const {
  Eigen::MatrixXd ht = Eigen::MatrixXd::Zero(num_dofs, size());
  for (int i = 0; i < size(); ++i) {
    Eigen::VectorXd col = Eigen::VectorXd::Zero(num_dofs);
    rows[i].AddTransposeTimes(1.0, col);
    ht.col(i) = col;
  }
  return ht;
}

void ConstraintRows::AddTransposeTimes(const Eigen::VectorXd& lambda, Eigen::VectorXd& f) const {
  PLIANT_ASSERT(lambda.size() == size());
  for (int i = 0; i < size(); ++i) rows[i].AddTransposeTimes(lambda[i], f);
}

ConstraintRow VertexRow(int node, const Vec3& direction) {
  PLIANT_ASSERT(direction.norm() > 0, "zero constraint direction");
  return {{node}, {1.0}, direction.normalized()};
}

ConstraintRow TriangleRow(const fem::Triangle& triangle, const Vec3& barycentric,
                          const Vec3& direction) {
  PLIANT_ASSERT(direction.norm() > 0, "zero constraint direction");
  return {{triangle[0], triangle[1], triangle[2]},
          {barycentric[0], barycentric[1], barycentric[2]},
          direction.normalized()};
}

Vec3 OutwardVertexNormal(const std::vector<Vec3>& points,
                         const std::vector<fem::Triangle>& boundary, int node) {
  // Only the triangles around `node` matter; VertexNormals over that star gives the same value.
  std::vector<fem::Triangle> star;
  for (const fem::Triangle& t : boundary)
    if (t[0] == node || t[1] == node || t[2] == node) star.push_back(t);
  if (star.empty()) return Vec3::Zero();
  return fem::VertexNormals(points, star)[node];
}

Vec3 OutwardTriangleNormal(const std::vector<Vec3>& points,
                           const std::vector<fem::Triangle>& boundary,
                           const fem::Triangle& triangle) {
  fem::Triangle key = triangle;
  std::sort(key.begin(), key.end());
  for (const fem::Triangle& t : boundary) {
    fem::Triangle s = t;
    std::sort(s.begin(), s.end());
    if (s != key) continue;
    const Vec3 n = (points[t[1]] - points[t[0]]).cross(points[t[2]] - points[t[0]]);
    return n.norm() > 0 ? Vec3(n.normalized()) : Vec3::Zero();
  }
  return Vec3::Zero();
}

}  // namespace pliant::inverse

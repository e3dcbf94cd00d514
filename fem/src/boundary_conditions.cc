#include "pliant/fem/boundary_conditions.h"

#include <Eigen/Dense>

#include "pliant/core/error.h"

namespace pliant::fem {

std::vector<int> SelectNodesInBox(std::span<const Vec3> points, const Vec3& min, const Vec3& max) {
  PLIANT_CHECK_INPUT((min.array() <= max.array()).all(), core::SourceLocation{},
                     "BoxROI: box min = (", min.transpose(), ") is above max = (", max.transpose(),
                     ") on some axis");
  std::vector<int> out;
  for (size_t i = 0; i < points.size(); ++i)
    if ((points[i].array() >= min.array()).all() && (points[i].array() <= max.array()).all())
      out.push_back(static_cast<int>(i));
  return out;
}

Vec3 AddPlaneForce(const PenaltyPlane& plane, const Eigen::VectorXd& x, Eigen::VectorXd& f) {
  const Vec3 n = plane.normal.normalized();
  Vec3 total = Vec3::Zero();
  for (Eigen::Index i = 0; i < x.size() / 3; ++i) {
    const double depth = plane.offset - n.dot(x.segment<3>(3 * i));
    if (depth > 0) {
      const Vec3 fi = plane.stiffness * depth * n;
      f.segment<3>(3 * i) += fi;
      total += fi;
    }
  }
  return total;
}

double MaxPenetration(const PenaltyPlane& plane, const Eigen::VectorXd& x) {
  const Vec3 n = plane.normal.normalized();
  double worst = 0;
  for (Eigen::Index i = 0; i < x.size() / 3; ++i)
    worst = std::max(worst, plane.offset - n.dot(x.segment<3>(3 * i)));
  return worst;
}

}  // namespace pliant::fem

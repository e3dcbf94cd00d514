// The nearest point of a triangle to a point, with its barycentric coordinates and the feature
// (vertex, edge or face) it lies on [Ericson, Real-Time Collision Detection, 2005, 5.1.5].
#pragma once

#include <Eigen/Core>

namespace pliant::fem {

struct TrianglePoint {
  Eigen::Vector3d point;        ///< nearest point (m)
  Eigen::Vector3d barycentric;  ///< weights of a, b, c (sum 1, each in [0, 1])
  /// 0, 1, 2: the vertex a, b, c; 3, 4, 5: the edges ab, bc, ca; 6: the face.
  int feature = 6;
};

/// Nearest point of triangle (a, b, c) to p. A zero-area triangle gives the nearest point of
/// its edges.
TrianglePoint ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace pliant::fem

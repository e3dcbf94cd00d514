#include "pliant/fem/closest_point.h"

#include <algorithm>
#include <array>

namespace pliant::fem {

TrianglePoint ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  using V = Eigen::Vector3d;
  // Voronoi regions of the vertices, then of the edges, else the face.
  const V ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {a, V(1, 0, 0), 0};
  const V bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {b, V(0, 1, 0), 1};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double t = d1 / (d1 - d3);
    return {a + t * ab, V(1 - t, t, 0), 3};
  }
  const V cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {c, V(0, 0, 1), 2};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);
    return {a + t * ac, V(1 - t, 0, t), 5};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b + t * (c - b), V(0, 1 - t, t), 4};
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) {  // degenerate (zero-area) triangle: the nearest of its edges
    const std::array<V, 3> corner{a, b, c};
    TrianglePoint best{a, V(1, 0, 0), 0};
    for (int e = 0; e < 3; ++e) {
      const V& u = corner[e];
      const V& v = corner[(e + 1) % 3];
      const V edge = v - u;
      const double len2 = edge.squaredNorm();
      const double t = len2 > 0 ? std::clamp(edge.dot(p - u) / len2, 0.0, 1.0) : 0.0;
      const V q = u + t * edge;
      if ((q - p).squaredNorm() < (best.point - p).squaredNorm()) {
        V w = V::Zero();
        w[e] = 1 - t;
        w[(e + 1) % 3] += t;
        best = {q, w, 3 + e};
      }
    }
    return best;
  }
  const double v = vb / sum, w = vc / sum;
  return {a + ab * v + ac * w, V(1 - v - w, v, w), 6};
}

}  // namespace pliant::fem

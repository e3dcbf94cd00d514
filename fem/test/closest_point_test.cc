// The nearest point of a triangle: against a dense sampling of the triangle, with barycentric
// coordinates that rebuild the point and a feature that matches where it lies.
#include "pliant/fem/closest_point.h"

#include <gtest/gtest.h>

#include <random>

namespace pliant::fem {
namespace {

TEST(ClosestPointOnTriangle, MatchesSamplingWithConsistentWeightsAndFeature) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d a(0, 0, 0), b(1, 0.1, 0), c(0.2, 0.9, 0.1);
  for (int trial = 0; trial < 400; ++trial) {
    const Eigen::Vector3d p(2 * u(rng), 2 * u(rng), u(rng));
    const TrianglePoint q = ClosestPointOnTriangle(p, a, b, c);
    double best = 1e9;
    const int n = 200;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const double s = double(i) / n, t = double(j) / n;
        best = std::min(best, (a + s * (b - a) + t * (c - a) - p).norm());
      }
    EXPECT_LE((q.point - p).norm(), best + 1e-12);
    EXPECT_GT((q.point - p).norm(), best - 0.01);  // the sampling is 1/200 fine
    EXPECT_NEAR(q.barycentric.sum(), 1.0, 1e-14);
    EXPECT_GE(q.barycentric.minCoeff(), 0.0);
    EXPECT_LT((q.barycentric[0] * a + q.barycentric[1] * b + q.barycentric[2] * c - q.point).norm(),
              1e-14);
    const int zeros = (q.barycentric.array() == 0).count();
    if (q.feature < 3) EXPECT_EQ(q.barycentric[q.feature], 1.0);
    else if (q.feature < 6) EXPECT_EQ(zeros, 1);
    else EXPECT_EQ(zeros, 0);
  }
}

TEST(ClosestPointOnTriangle, CollapsedTriangleGivesTheNearestEdgePoint) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(2, 0, 0);  // on a line
  const TrianglePoint q = ClosestPointOnTriangle({1.5, 1, 0}, a, b, c);
  EXPECT_LT((q.point - Eigen::Vector3d(1.5, 0, 0)).norm(), 1e-15);
  EXPECT_LT((q.barycentric[0] * a + q.barycentric[1] * b + q.barycentric[2] * c - q.point).norm(),
            1e-15);
}

}  // namespace
}  // namespace pliant::fem

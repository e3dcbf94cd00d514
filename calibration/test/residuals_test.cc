// Eq. (4) against brute-force nearest neighbours, and its exact value in a case done by hand.
#include "pliant/calibration/residuals.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace pliant::calibration {
namespace {

double BruteNearest2(const Eigen::Vector3d& q, const std::vector<Eigen::Vector3d>& s) {
  double best = HUGE_VAL;
  for (const auto& p : s) best = std::min(best, (p - q).squaredNorm());
  return best;
}

TEST(ChamferError, MatchesBruteForce) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 0.02);
  std::vector<Eigen::Vector3d> x(300), y(2000);
  for (auto& p : x) p = {g(rng), g(rng), g(rng)};
  for (auto& p : y) p = {g(rng), g(rng), g(rng) + 0.003};
  std::vector<bool> visible(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) visible[i] = (i % 3) != 0;
  const PointTree tree(y);
  const double alpha = 0.7;
  const ChamferResult r = ChamferError(x, visible, tree, alpha);
  std::vector<Eigen::Vector3d> xv;
  double sx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!visible[i]) {
      EXPECT_TRUE(std::isnan(r.vertex_residual[i]));
      continue;
    }
    xv.push_back(x[i]);
    const double d2 = BruteNearest2(x[i], y);
    sx += d2;
    EXPECT_NEAR(r.vertex_residual[i], std::sqrt(d2), 1e-15);
  }
  double sy = 0;
  for (std::size_t j = 0; j < y.size(); ++j) {
    const double d2 = BruteNearest2(y[j], xv);
    sy += d2;
    EXPECT_NEAR(r.cloud_residual[j], std::sqrt(d2), 1e-15);
  }
  EXPECT_EQ(r.n_visible, 200);
  EXPECT_EQ(r.n_cloud, 2000);
  EXPECT_NEAR(r.term_x, sx / 200, 1e-18);
  EXPECT_NEAR(r.term_y, sy / 2000, 1e-18);
  EXPECT_NEAR(r.error, sx / 200 + alpha * sy / 2000, 1e-18);
}

TEST(ChamferError, HandComputedCase) {
  // X_V = {(0,0,0), (1,0,0)}, Y = {(0,0,0.1), (1,0,0.3), (2,0,0)}:
  // term_x = (0.01 + 0.09) / 2 = 0.05; term_y = (0.01 + 0.09 + 1) / 3.
  const std::vector<Eigen::Vector3d> x = {{0, 0, 0}, {1, 0, 0}, {5, 5, 5}};
  const PointTree y({{0, 0, 0.1}, {1, 0, 0.3}, {2, 0, 0}});
  const ChamferResult r = ChamferError(x, {true, true, false}, y, 2.0);
  EXPECT_NEAR(r.term_x, 0.05, 1e-15);
  EXPECT_NEAR(r.term_y, 1.1 / 3, 1e-15);
  EXPECT_NEAR(r.error, 0.05 + 2.2 / 3, 1e-15);
}

TEST(ChamferError, NothingVisibleIsInfinite) {
  const PointTree y({{0, 0, 0}});
  EXPECT_TRUE(std::isinf(ChamferError({{1, 1, 1}}, std::vector<bool>{false}, y, 1.0).error));
}

TEST(ChamferError, TwoSetsVersionMatchesBruteForce) {
  // model_x for the first term, the superset model_y for the second.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  std::vector<Eigen::Vector3d> mx(100), my, y(500);
  for (auto& p : mx) p = {u(rng), u(rng), u(rng)};
  my = mx;
  for (int k = 0; k < 80; ++k) my.push_back({u(rng), u(rng), u(rng)});
  for (auto& p : y) p = {u(rng), u(rng), u(rng)};
  const ChamferResult r = ChamferError(mx, my, PointTree(y), 0.5);
  double sx = 0, sy = 0;
  for (const auto& p : mx) sx += BruteNearest2(p, y);
  for (const auto& p : y) sy += BruteNearest2(p, my);
  EXPECT_NEAR(r.error, sx / 100 + 0.5 * sy / 500, 1e-16);
}

}  // namespace
}  // namespace pliant::calibration

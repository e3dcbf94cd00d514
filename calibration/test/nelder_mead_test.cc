// The multi-start bounded Nelder-Mead on functions with known minima, and its trace.
#include "pliant/calibration/nelder_mead.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>

namespace pliant::calibration {
namespace {

TEST(NelderMead, FindsTheMinimumOfAnIllConditionedQuadratic) {
  const Eigen::Vector2d target(0.3, 0.7);
  Eigen::Matrix2d a;
  a << 50, 9, 9, 2;  // condition number ~ 500, correlated coordinates
  auto f = [&](const Eigen::VectorXd& u) {
    const Eigen::Vector2d d = u - target;
    return d.dot(a * d) + 1.0;
  };
  NelderMeadOptions o;
  o.xtol_abs = 1e-8;
  o.ftol_rel = 1e-15;
  o.max_evaluations = 1000;
  o.merge_radius = 0;  // every start to convergence
  o.basin_radius = 0;
  const NelderMeadResult r = MinimizeNelderMead(f, 2, o);
  ASSERT_EQ(r.starts.size(), 3u);
  for (const auto& s : r.starts) EXPECT_LT((s.u - target).norm(), 1e-5);
  EXPECT_NEAR(r.value, 1.0, 1e-9);
  int total = 0;
  for (const auto& s : r.starts) total += s.evaluations;
  EXPECT_EQ(total, r.evaluations);
  // Trace: per start, best <= intermediate <= worst, and best never increases.
  for (std::size_t k = 0; k < r.trace.size(); ++k) {
    const auto& row = r.trace[k];
    EXPECT_LE(row.best, row.intermediate);
    EXPECT_LE(row.intermediate, row.worst);
    if (k > 0 && r.trace[k - 1].start == row.start) {
      EXPECT_LE(row.best, r.trace[k - 1].best);
      EXPECT_LE(row.worst, r.trace[k - 1].worst);
    }
    EXPECT_NEAR(f(row.best_u), row.best, 1e-15);
  }
  EXPECT_LT(r.trace.back().worst - r.trace.back().best, 1e-8);
}

TEST(NelderMead, RespectsTheBoundsWhenTheMinimumIsOutside) {
  // Unconstrained minimum at (1.4, -0.2): the bounded one is the corner (1, 0).
  auto f = [](const Eigen::VectorXd& u) {
    return std::pow(u[0] - 1.4, 2) + std::pow(u[1] + 0.2, 2);
  };
  NelderMeadOptions o;
  o.xtol_abs = 1e-9;
  o.ftol_rel = 1e-15;
  o.max_evaluations = 2000;
  const NelderMeadResult r = MinimizeNelderMead(f, 2, o);
  EXPECT_NEAR(r.u[0], 1.0, 1e-6);
  EXPECT_NEAR(r.u[1], 0.0, 1e-6);
  for (const auto& row : r.trace) {
    EXPECT_GE(row.best_u.minCoeff(), 0.0);
    EXPECT_LE(row.best_u.maxCoeff(), 1.0);
  }
}

TEST(NelderMead, SeveralStartsEscapeALocalMinimum) {
  // Two wells in 1-D: a shallow one at 0.15 and the global one at 0.8. A start in the left
  // well ends there; the best over the three starts is the global minimum.
  auto f = [](const Eigen::VectorXd& u) {
    const double x = u[0];
    return std::min(std::pow((x - 0.15) / 0.1, 2) + 0.5, std::pow((x - 0.8) / 0.1, 2));
  };
  NelderMeadOptions o;
  o.initial_step = 0.05;
  o.xtol_abs = 1e-9;
  const NelderMeadResult r = MinimizeNelderMead(f, 1, o);
  EXPECT_NEAR(r.starts[0].u[0], 0.15, 1e-4);  // start at 1/6: the local well
  EXPECT_NEAR(r.u[0], 0.8, 1e-4);
  EXPECT_NEAR(r.value, 0.0, 1e-8);
}

TEST(NelderMead, AStartInAnEarlierBasinIsStoppedThere) {
  // One well: the later starts enter the first start's basin and stop at their best point
  // (no better than the first end), with far fewer evaluations and the same optimum; with
  // merge_radius 0 and basin_radius 0 each runs to convergence.
  const Eigen::Vector2d target(0.3, 0.7);
  auto f = [&](const Eigen::VectorXd& u) { return (u - target).squaredNorm() + 1.0; };
  for (const double basin : {0.0, NelderMeadOptions{}.basin_radius}) {
    NelderMeadOptions o;
    o.xtol_abs = 1e-6;
    o.basin_radius = basin;
      const NelderMeadResult merged = MinimizeNelderMead(f, 2, o);
    o.merge_radius = 0;
    o.basin_radius = 0;
    const NelderMeadResult full = MinimizeNelderMead(f, 2, o);
    ASSERT_EQ(merged.starts.size(), 3u);
    EXPECT_EQ(merged.starts[0].merged_into, -1);
    for (int s : {1, 2}) {
      const StartResult& r = merged.starts[s];
      EXPECT_EQ(r.merged_into, 0) << s;
      EXPECT_EQ(r.nlopt_result, -5) << s;  // NLOPT_FORCED_STOP
      const double d = (r.u - merged.starts[0].u).lpNorm<Eigen::Infinity>();
      if (basin == 0) {
        EXPECT_LE(d, NelderMeadOptions{}.merge_radius);
        EXPECT_EQ(r.basin_test_evaluations, 0);
      } else {
        // Stopped by the hill-valley test far from the end (the bowl has no hill), after
        // one or two test points.
        EXPECT_GT(d, NelderMeadOptions{}.merge_radius) << s;
        EXPECT_LE(d, basin);
        EXPECT_GE(r.basin_test_evaluations, 1);
        EXPECT_LE(r.basin_test_evaluations, 2);
      }
      EXPECT_GE(r.value, merged.starts[0].value);
      EXPECT_DOUBLE_EQ(f(r.u), r.value);  // the reported point is where that value was found
      EXPECT_LT(r.evaluations, full.starts[s].evaluations) << s;
      EXPECT_EQ(full.starts[s].merged_into, -1);
    }
    EXPECT_EQ(merged.u, full.starts[0].u);
    EXPECT_EQ(merged.value, full.starts[0].value);
    int total = 0;
    for (const auto& s : merged.starts) total += s.evaluations;
    EXPECT_EQ(total, merged.evaluations);  // the test points are counted
  }
}

TEST(NelderMead, TheHillValleyTestKeepsAStartInASeparateNearbyWell) {
  // Two wells 0.2 apart, within the basin radius: the global one at 0.45 (value 0) and a
  // shallower one at 0.65 (0.2), a hill between. The second start, in the shallow well,
  // comes within the radius of the first end at once; the test point on the segment lies on
  // the hill, so it is not merged and converges to its own minimum.
  auto f = [](const Eigen::VectorXd& u) {
    const double x = u[0];
    return std::min(std::pow((x - 0.45) / 0.05, 2), std::pow((x - 0.65) / 0.05, 2) + 0.2);
  };
  NelderMeadOptions o;
  o.centres = {Eigen::VectorXd::Constant(1, 0.42), Eigen::VectorXd::Constant(1, 0.68)};
  o.initial_step = 0.02;
  o.xtol_abs = 1e-7;
  const NelderMeadResult r = MinimizeNelderMead(f, 1, o);
  ASSERT_EQ(r.starts.size(), 2u);
  EXPECT_NEAR(r.starts[0].u[0], 0.45, 1e-5);
  EXPECT_EQ(r.starts[1].merged_into, -1);
  EXPECT_GE(r.starts[1].basin_test_evaluations, 1);  // tested, and a hill found
  EXPECT_NEAR(r.starts[1].u[0], 0.65, 1e-5);
  EXPECT_NEAR(r.starts[1].value, 0.2, 1e-8);
  EXPECT_NEAR(r.u[0], 0.45, 1e-5);
  // Without the hill (one well at 0.45 only), the same second start is merged.
  auto bowl = [](const Eigen::VectorXd& u) { return std::pow((u[0] - 0.45) / 0.05, 2); };
  const NelderMeadResult one = MinimizeNelderMead(bowl, 1, o);
  EXPECT_EQ(one.starts[1].merged_into, 0);
  EXPECT_LT(one.starts[1].evaluations, r.starts[1].evaluations);
}

// The stop flag (set, as by a signal handler, during the 7th call) ends the search before the
// next call: the best point evaluated so far is the result and the later starts do not run.
TEST(NelderMead, AStopRequestEndsTheSearchWithTheBestPointSoFar) {
  std::atomic<bool> stop{false};
  std::vector<std::pair<double, Eigen::VectorXd>> calls;
  auto f = [&](const Eigen::VectorXd& u) {
    const double v = (u - Eigen::Vector2d(0.3, 0.7)).squaredNorm();
    calls.emplace_back(v, u);
    if (calls.size() == 7) stop = true;
    return v;
  };
  NelderMeadOptions o;
  o.stop = &stop;
  const NelderMeadResult r = MinimizeNelderMead(f, 2, o);
  EXPECT_TRUE(r.stopped);
  EXPECT_EQ(r.evaluations, 7);
  ASSERT_EQ(r.starts.size(), 1u);
  EXPECT_EQ(r.starts[0].nlopt_result, -5);
  const auto best = *std::min_element(calls.begin(), calls.end(), [](const auto& a, const auto& b) {
    return a.first < b.first;
  });
  EXPECT_EQ(r.value, best.first);
  EXPECT_EQ(r.u, best.second);
  // Set before the first call: nothing evaluated, no start, no point.
  const NelderMeadResult none = MinimizeNelderMead(f, 2, o);
  EXPECT_TRUE(none.stopped);
  EXPECT_EQ(none.evaluations, 0);
  EXPECT_TRUE(none.starts.empty());
  EXPECT_EQ(none.u.size(), 0);
}

TEST(NelderMead, StartingPointsAreALatinHypercube) {
  const auto p = StartingPoints(2, 3);
  ASSERT_EQ(p.size(), 3u);
  for (int i = 0; i < 2; ++i) {
    std::vector<double> c;
    for (const auto& u : p) c.push_back(u[i]);
    std::sort(c.begin(), c.end());
    EXPECT_NEAR(c[0], 1.0 / 6, 1e-15);
    EXPECT_NEAR(c[1], 0.5, 1e-15);
    EXPECT_NEAR(c[2], 5.0 / 6, 1e-15);
  }
}

}  // namespace
}  // namespace pliant::calibration

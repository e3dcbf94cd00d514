// The profile of the error along nu (profile.h) on shapes with a closed form: x = X + a(nu) / E,
// a linear-elastic body's response to fixed loads, with a(nu) quadratic in nu (which the
// profile's model reproduces exactly) or not. The least squares over s = 1 / E then has the
// closed form e_p(nu) = |y|^2 - (a . y)^2 / |a|^2 (y = target - X).
#include "pliant/calibration/profile.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace pliant::calibration {
namespace {

struct Problem {
  Eigen::VectorXd rest, target;
  // a(nu), per coordinate.
  std::function<Eigen::VectorXd(double)> a;
  std::function<bool(double, double)> fails = [](double, double) { return false; };
  int solves = 0;
  std::vector<std::pair<double, double>> solved;  // (E, nu)

  Eigen::VectorXd Shape(double young, double nu) const { return rest + a(nu) / young; }
  double Error(const std::vector<Eigen::VectorXd>& x) const {
    return (x.front() - target).squaredNorm();
  }
  // The closed-form profile and the E that attains it.
  double Profile(double nu, double* young = nullptr) const {
    const Eigen::VectorXd an = a(nu), y = target - rest;
    if (young != nullptr) *young = an.squaredNorm() / an.dot(y);
    return y.squaredNorm() - an.dot(y) * an.dot(y) / an.squaredNorm();
  }
  ProfileSolve Solver() {
    return [this](double young, double nu, const std::vector<Eigen::VectorXd>*) {
      ++solves;
      solved.emplace_back(young, nu);
      ShapeSample s;
      s.ok = !fails(young, nu);
      s.shapes = {Shape(young, nu)};
      s.error = s.ok ? Error(s.shapes) : 1e300;
      return s;
    };
  }
  std::function<double(const std::vector<Eigen::VectorXd>&)> ShapeError() const {
    return [this](const std::vector<Eigen::VectorXd>& x) { return Error(x); };
  }
};

// A quadratic a(nu) on 40 coordinates; target = the shape at (truth_e, truth_nu) plus a fixed
// perturbation (a misfit no (E, nu) removes, as a model error leaves).
Problem QuadraticProblem(double truth_e, double truth_nu, double misfit) {
  Problem p;
  p.rest = Eigen::VectorXd::LinSpaced(40, 0.0, 1.0);
  p.a = [](double nu) {
    Eigen::VectorXd v(40);
    for (int i = 0; i < 40; ++i) {
      const double w = (i + 1) / 40.0;
      v[i] = 1000 * (w * (1 + 0.5 * nu) + (1 - w) * (0.2 + nu * nu));
    }
    return v;
  };
  p.target = p.Shape(truth_e, truth_nu);
  for (int i = 0; i < 40; ++i) p.target[i] += misfit * std::sin(1.7 * i);
  return p;
}

ShapeSample Optimum(const Problem& p, double young, double nu) {
  ShapeSample s;
  s.ok = true;
  s.shapes = {p.Shape(young, nu)};
  s.error = p.Error(s.shapes);
  return s;
}

// The optimum of the closed form, by a fine scan (the profile starts from the caller's optimum).
double ArgminProfile(const Problem& p, double lo, double hi) {
  double best = lo, value = p.Profile(lo);
  for (int k = 1; k <= 20000; ++k) {
    const double nu = lo + (hi - lo) * k / 20000;
    if (p.Profile(nu) < value) value = p.Profile(nu), best = nu;
  }
  return best;
}

TEST(NuProfile, EqualsTheClosedFormAndCrossesWhereItDoes) {
  Problem p = QuadraticProblem(5000, 0.3, 2e-3);
  const double nu0 = ArgminProfile(p, 0.0, 0.49);
  double e0 = 0;
  p.Profile(nu0, &e0);
  ProfileOptions o;
  o.grid_step = 0.01;
  o.tolerance = 1e-7;
  const double increment = 0.5 * (p.Profile(0.2) - p.Profile(nu0));
  const NuProfile r = ProfileAlongNu(p.Solver(), p.ShapeError(), {p.rest}, Optimum(p, e0, nu0), e0,
                                     nu0, 100, 1e7, 0.0, 0.49, increment, o);
  ASSERT_TRUE(r.computed);
  ASSERT_GE(r.points.size(), 5u);
  for (const auto& pt : r.points) {
    double young = 0;
    const double exact = p.Profile(pt.nu, &young);
    EXPECT_NEAR(pt.error, exact, 1e-9 * p.target.squaredNorm()) << "nu " << pt.nu;
    EXPECT_NEAR(pt.young / young, 1.0, 1e-5) << "nu " << pt.nu;
  }
  // The crossings of the closed form, by bisection.
  auto cross = [&](double inside, double outside) {
    for (int it = 0; it < 100; ++it) {
      const double mid = 0.5 * (inside + outside);
      (p.Profile(mid) - p.Profile(nu0) <= increment ? inside : outside) = mid;
    }
    return inside;
  };
  const double low = cross(nu0, 0.0), high = cross(nu0, 0.49);
  // Linear interpolation between points 0.01 apart on a smooth profile.
  EXPECT_NEAR(r.low, low, 2e-3);
  EXPECT_NEAR(r.high, high, 2e-3);
  EXPECT_FALSE(r.low_open);
  EXPECT_FALSE(r.high_open);
  EXPECT_NEAR(r.threshold - r.optimum_error, increment, 1e-15);
  // Each side stopped two points past its crossing, and the solves were the nodes (0.02 to 0.1
  // apart) and the two checks, far fewer than the points.
  EXPECT_LE(r.points.front().nu, low);
  EXPECT_GE(r.points.back().nu, high);
  EXPECT_EQ(p.solves, r.solves);
  EXPECT_EQ(r.solves, static_cast<int>(r.nodes.size()) - 1 + static_cast<int>(r.checks.size()));
  EXPECT_LT(r.solves, static_cast<int>(r.points.size()) / 2);
  for (std::size_t k = 1; k < r.nodes.size(); ++k) {
    EXPECT_LE(r.nodes[k] - r.nodes[k - 1], 0.1 + 1e-12);
    EXPECT_GE(r.nodes[k] - r.nodes[k - 1], 0.02 - 1e-12);
  }
  // The model is exact here: the checks' real errors are the modelled ones.
  ASSERT_EQ(r.checks.size(), 2u);
  for (const auto& c : r.checks) EXPECT_NEAR(c.real_error, c.model_error, 1e-12);
}

TEST(NuProfile, AnOptimumShortOfTheFloorIsFoundLowerAndTheIntervalIsAroundTheFloor) {
  Problem p = QuadraticProblem(5000, 0.3, 2e-3);
  const double floor = ArgminProfile(p, 0.0, 0.49);
  double e_floor = 0;
  p.Profile(floor, &e_floor);
  // The caller's optimum 0.06 off the floor, at the E that is best there.
  const double start = floor + 0.06;
  double e_start = 0;
  p.Profile(start, &e_start);
  ProfileOptions o;
  o.grid_step = 0.01;
  o.tolerance = 1e-7;
  const double increment = 0.2 * (p.Profile(start) - p.Profile(floor));
  const NuProfile r = ProfileAlongNu(p.Solver(), p.ShapeError(), {p.rest},
                                     Optimum(p, e_start, start), e_start, start, 100, 1e7, 0.0,
                                     0.49, increment, o);
  EXPECT_LT(r.least_error, r.optimum_error);
  EXPECT_NEAR(r.least_nu, floor, 0.01 / 2 + 1e-12);  // the grid point nearest the floor
  double young = 0;
  p.Profile(r.least_nu, &young);
  EXPECT_NEAR(r.least_young / young, 1.0, 1e-5);
  EXPECT_NEAR(r.threshold, r.least_error + increment, 1e-15);
  EXPECT_LT(r.low, floor);
  EXPECT_GT(r.high, floor);
  EXPECT_LT(r.high, start);  // the caller's optimum is above the threshold
}

TEST(NuProfile, AValleyWhereEveryNuIsMatchedByAnEIsOpenOnBothSides) {
  // a(nu) = (1 + nu) c: any nu is undone by E = E0 (1 + nu) / (1 + nu0); the profile is flat.
  Problem p;
  p.rest = Eigen::VectorXd::Zero(20);
  p.a = [](double nu) { return Eigen::VectorXd(Eigen::VectorXd::LinSpaced(20, 1.0, 3.0) * (1 + nu)); };
  p.target = p.Shape(2000, 0.25);
  ProfileOptions o;
  o.tolerance = 1e-6;
  const NuProfile r = ProfileAlongNu(p.Solver(), p.ShapeError(), {p.rest}, Optimum(p, 2000, 0.25),
                                     2000, 0.25, 100, 1e7, 0.0, 0.49, 1e-12, o);
  EXPECT_TRUE(r.low_open);
  EXPECT_TRUE(r.high_open);
  EXPECT_DOUBLE_EQ(r.low, 0.0);
  EXPECT_DOUBLE_EQ(r.high, 0.49);
  EXPECT_NEAR(r.extent(), 0.49, 1e-12);
  for (const auto& pt : r.points) {
    EXPECT_LT(pt.error, 1e-9 * p.target.squaredNorm());
    EXPECT_NEAR(pt.young / (2000 * (1 + pt.nu) / 1.25), 1.0, 1e-5);
  }
}

TEST(NuProfile, ANodeWithoutEquilibriumEndsItsSideAndSaysSo) {
  Problem p = QuadraticProblem(5000, 0.3, 0.0);
  p.fails = [](double, double nu) { return nu > 0.36; };
  // A threshold so high that nothing crosses it: the low side is open at the bound, the high
  // side ends at the last node that solved.
  const NuProfile r = ProfileAlongNu(p.Solver(), p.ShapeError(), {p.rest}, Optimum(p, 5000, 0.3),
                                     5000, 0.3, 100, 1e7, 0.0, 0.49, 1e9);
  EXPECT_TRUE(r.low_open);
  EXPECT_TRUE(r.high_open);
  EXPECT_EQ(r.low, 0.0);
  EXPECT_LE(r.high, 0.36 + 1e-12);
  EXPECT_GE(r.high, 0.3);
  EXPECT_NE(r.note.find("no equilibrium at nu = "), std::string::npos) << r.note;
  for (const auto& pt : r.points) EXPECT_LE(pt.nu, 0.36 + 1e-12);
}

TEST(NuProfile, TheChecksRevealAModelThatIsNotExact) {
  // x = X + a(nu) / E^1.3: the 1/E scaling from a node's E is then only approximate, and the
  // checks, solved at their own (E, nu), differ from the modelled error there.
  Problem p = QuadraticProblem(3000, 0.25, 1e-3);
  ProfileSolve solve = [&](double young, double nu, const std::vector<Eigen::VectorXd>*) {
    ShapeSample s;
    s.ok = true;
    s.shapes = {p.rest + p.a(nu) * (std::pow(3000.0, 0.3) / std::pow(young, 1.3))};
    s.error = p.Error(s.shapes);
    return s;
  };
  const ShapeSample opt = solve(3000, 0.25, nullptr);
  const NuProfile r = ProfileAlongNu(solve, p.ShapeError(), {p.rest}, opt, 3000, 0.25, 100, 1e7,
                                     0.0, 0.49, 0.5 * (p.Profile(0.15) - p.Profile(0.25)));
  ASSERT_EQ(r.checks.size(), 2u);
  for (const auto& c : r.checks) {
    EXPECT_TRUE(std::isfinite(c.real_error));
    EXPECT_GT(std::abs(c.real_error - c.model_error), 1e-6 * c.real_error) << "nu " << c.nu;
  }
}

}  // namespace
}  // namespace pliant::calibration

// The trust-region search over a linearised forward model (linearised_search.h), on shapes
// with a closed form: x = X + a(nu) / E, the exact form of a linear-elastic body's response to
// fixed loads, with a(nu) nonlinear in nu.
#include "pliant/calibration/linearised_search.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

namespace pliant::calibration {
namespace {

// Unit coordinates: u0 -> E = 100 exp(u0 ln 1e5) (log), u1 -> nu = 0.49 u1 (lin).
constexpr double kLogSpan = 11.512925464970229;  // ln 1e5
double YoungOf(double u) { return 100 * std::exp(u * kLogSpan); }
double NuOf(double u) { return 0.49 * u; }

struct Problem {
  Eigen::VectorXd rest;
  Eigen::VectorXd target;
  int solves = 0;
  // a(nu): a bulge that grows as nu / (1 - 2 nu)^0.3 on some coordinates, a sag on others.
  Eigen::VectorXd Shape(const Eigen::VectorXd& u) const {
    const double e = YoungOf(u[0]), nu = NuOf(u[1]);
    Eigen::VectorXd a(rest.size());
    for (Eigen::Index i = 0; i < a.size(); ++i) {
      const double w = static_cast<double>(i + 1) / static_cast<double>(a.size());
      a[i] = 1000 * (w * (1 + 2 * nu * nu) + (1 - w) * nu / std::pow(1 - 2 * nu, 0.3));
    }
    return rest + a / e;
  }
  double Error(const std::vector<Eigen::VectorXd>& x) const {
    return (x.front() - target).squaredNorm();
  }
};

Problem MakeProblem(const Eigen::Vector2d& truth) {
  Problem p;
  p.rest = Eigen::VectorXd::LinSpaced(30, 0.0, 1.0);
  p.target = p.rest;
  p.target = p.Shape(truth);
  return p;
}

TEST(LinearisedSearch, TheModelIsExactAlongYoungsModulusAndFirstOrderInTheOthers) {
  const Problem p = MakeProblem(Eigen::Vector2d(0.4, 0.6));
  const Eigen::VectorXd u0 = Eigen::Vector2d(0.35, 0.5);
  const double h = 1e-5;  // central differences: O(h^2)
  std::vector<std::vector<Eigen::VectorXd>> jacobian(2);
  for (int j = 0; j < 2; ++j) {
    Eigen::VectorXd plus = u0, minus = u0;
    plus[j] += h;
    minus[j] -= h;
    jacobian[j] = {(p.Shape(plus) - p.Shape(minus)) / (2 * h)};
  }
  const LinearisedShapeModel model({p.rest}, u0, {p.Shape(u0)}, jacobian, 0, kLogSpan);
  // Along E, far away (a factor e^{0.3 ln 1e5} = 31.6): exact up to the finite difference.
  const Eigen::VectorXd far = Eigen::Vector2d(0.65, 0.5);
  EXPECT_NEAR((model.Shapes(far).front() - p.Shape(far)).norm() /
                  (p.Shape(far) - p.rest).norm(), 0, 1e-5);
  // Along nu: error of second order in the step (it drops 4x when the step halves).
  const double d1 = (model.Shapes(Eigen::Vector2d(0.35, 0.6)).front() -
                     p.Shape(Eigen::Vector2d(0.35, 0.6))).norm();
  const double d2 = (model.Shapes(Eigen::Vector2d(0.35, 0.55)).front() -
                     p.Shape(Eigen::Vector2d(0.35, 0.55))).norm();
  EXPECT_NEAR(d1 / d2, 4.0, 0.3);
  // Without the scaling the same far point along E is off by a large fraction.
  const LinearisedShapeModel plain({p.rest}, u0, {p.Shape(u0)}, jacobian, -1, 1.0);
  EXPECT_GT((plain.Shapes(far).front() - p.Shape(far)).norm() /
                (p.Shape(far) - p.rest).norm(), 0.5);
}

TEST(LinearisedSearch, FindsTheMinimumWithFewSolvesFromAFarStart) {
  const Eigen::Vector2d truth(0.42, 0.78);  // E = 12.6 kPa, nu = 0.38
  Problem p = MakeProblem(truth);
  auto exact = [&](const Eigen::VectorXd& u, const std::vector<Eigen::VectorXd>*) {
    ++p.solves;
    ShapeSample s;
    s.shapes = {p.Shape(u)};
    s.error = p.Error(s.shapes);
    s.ok = true;
    return s;
  };
  auto shape_error = [&](const std::vector<Eigen::VectorXd>& x) { return p.Error(x); };
  LinearisedSearchOptions o;
  o.scaled_parameter = 0;
  o.scaled_natural_per_unit = kLogSpan;
  o.max_iterations = 30;
  const LinearisedSearchResult r = MinimizeLinearisedModel(
      exact, shape_error, {p.rest}, Eigen::Vector2d(0.3, 0.4), o);
  ASSERT_TRUE(r.converged);
  EXPECT_FALSE(r.failed);
  EXPECT_NEAR(r.u[0], truth[0], 2e-3);
  EXPECT_NEAR(r.u[1], truth[1], 2e-3);
  EXPECT_EQ(r.solves, p.solves);
  // n + 1 = 3 solves per iteration at most, plus the start and the last model.
  EXPECT_LE(r.solves, 3 * r.iterations + 3);
  EXPECT_LT(r.solves, 40);
  ASSERT_FALSE(r.model.empty());
  EXPECT_NEAR((r.model.centre() - r.u).norm(), 0, 1e-15);
  for (std::size_t i = 1; i < r.trace.size(); ++i)
    EXPECT_LE(r.trace[i].best, r.trace[i - 1].best);  // accepted values never rise
}

TEST(LinearisedSearch, AStepThatRaisesTheRealErrorIsRejectedAndTheRegionShrinks) {
  // x(u) = (u, u^2) against the target (1, 0): the model at u = 0, x = (u, 0), promises the
  // target itself at u = 1, where the real error is as large as at the start. That step must
  // be rejected, the region shrink, and the search end at the real minimum: 2 (u - 1) + 4 u^3
  // = 0, u = 0.589754.
  auto shape = [](const Eigen::VectorXd& u) { return Eigen::Vector2d(u[0], u[0] * u[0]); };
  const Eigen::Vector2d target(1, 0);
  auto exact = [&](const Eigen::VectorXd& u, const std::vector<Eigen::VectorXd>*) {
    ShapeSample s;
    s.shapes = {shape(u)};
    s.error = (s.shapes[0] - target).squaredNorm();
    s.ok = true;
    return s;
  };
  auto shape_error = [&](const std::vector<Eigen::VectorXd>& x) {
    return (x[0] - target).squaredNorm();
  };
  LinearisedSearchOptions o;
  o.sensitivity_step = 1e-4;
  o.initial_radius = 1.0;
  o.max_radius = 1.0;
  o.xtol = 1e-4;
  o.max_iterations = 60;
  const LinearisedSearchResult r = MinimizeLinearisedModel(
      exact, shape_error, {Eigen::Vector2d::Zero()}, Eigen::VectorXd::Zero(1), o);
  EXPECT_TRUE(r.converged);
  ASSERT_FALSE(r.trace.empty());
  EXPECT_GT(r.trace.front().worst, r.trace.front().best - 1e-12);  // the first trial rejected
  EXPECT_NEAR(r.trace.front().best, 1.0, 1e-12);                   // and the start kept
  EXPECT_NEAR(r.u[0], 0.589754, 1e-3);
}

TEST(LinearisedSearch, AFailedStartAndAStopAreReported) {
  Problem p = MakeProblem(Eigen::Vector2d(0.4, 0.5));
  auto failing = [&](const Eigen::VectorXd&, const std::vector<Eigen::VectorXd>*) {
    return ShapeSample{};
  };
  auto shape_error = [&](const std::vector<Eigen::VectorXd>& x) { return p.Error(x); };
  const LinearisedSearchResult f = MinimizeLinearisedModel(
      failing, shape_error, {p.rest}, Eigen::Vector2d(0.5, 0.5), LinearisedSearchOptions{});
  EXPECT_TRUE(f.failed);
  EXPECT_FALSE(f.converged);
  EXPECT_EQ(f.solves, 1);

  std::atomic<bool> stop{true};
  LinearisedSearchOptions o;
  o.stop = &stop;
  int calls = 0;
  auto exact = [&](const Eigen::VectorXd& u, const std::vector<Eigen::VectorXd>*) {
    ++calls;
    ShapeSample s;
    s.shapes = {p.Shape(u)};
    s.error = p.Error(s.shapes);
    s.ok = true;
    return s;
  };
  const LinearisedSearchResult s = MinimizeLinearisedModel(exact, shape_error, {p.rest},
                                                           Eigen::Vector2d(0.5, 0.5), o);
  EXPECT_TRUE(s.stopped);
  EXPECT_EQ(calls, 0);
}

TEST(LinearisedSearch, TheTrialSolveStartsFromTheModelsPrediction) {
  Problem p = MakeProblem(Eigen::Vector2d(0.45, 0.7));
  int guessed = 0;
  double guess_error = 0;
  auto exact = [&](const Eigen::VectorXd& u, const std::vector<Eigen::VectorXd>* guess) {
    ShapeSample s;
    s.shapes = {p.Shape(u)};
    s.error = p.Error(s.shapes);
    s.ok = true;
    if (guess != nullptr) {
      ++guessed;
      guess_error = std::max(guess_error, ((*guess)[0] - s.shapes[0]).norm() /
                                              (s.shapes[0] - p.rest).norm());
    }
    return s;
  };
  auto shape_error = [&](const std::vector<Eigen::VectorXd>& x) { return p.Error(x); };
  LinearisedSearchOptions o;
  o.scaled_parameter = 0;
  o.scaled_natural_per_unit = kLogSpan;
  const LinearisedSearchResult r = MinimizeLinearisedModel(
      exact, shape_error, {p.rest}, Eigen::Vector2d(0.4, 0.6), o);
  EXPECT_TRUE(r.converged);
  EXPECT_GT(guessed, 0);
  EXPECT_LT(guess_error, 0.1);  // the prediction is within 10 % of the displacement
}

}  // namespace
}  // namespace pliant::calibration

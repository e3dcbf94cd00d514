#include "pliant/hand/clik.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <nlopt.hpp>
#include <random>

#include "hand_test_util.h"
#include "pliant/core/error.h"

namespace pliant::hand {
namespace {

using test::RightHand;
const std::vector<int> kThumbIndexMiddle = {0, 1, 2};
const std::vector<int> kAllFingers = {0, 1, 2, 3, 4};

Eigen::Matrix3Xd TipsAt(const HandModel& model, const Eigen::VectorXd& m) {
  KinematicsData data(model);
  SetMotorPositions(model, m, &data);
  ComputeForwardKinematics(model, &data);
  return data.p_WT;
}

double Cost(const HandModel& model, const std::vector<int>& fingers, const Eigen::VectorXd& m,
            const Eigen::Matrix3Xd& x_d) {
  const Eigen::Matrix3Xd p = TipsAt(model, m);
  double cost = 0;
  for (int f : fingers) cost += (x_d.col(f) - p.col(f)).squaredNorm();
  return cost;
}

struct ConvergenceStats {
  int trials = 0, converged = 0, boundary_minima = 0, max_iterations = 0;
  double worst_error = 0;
};

// Norm of the projected gradient of ½ Σ |x_d − x_e|² at m (zero at a box-constrained KKT point).
double ProjectedGradient(const HandModel& model, const std::vector<int>& fingers,
                         const Eigen::VectorXd& m, const Eigen::Matrix3Xd& x_d, bool* at_bound) {
  KinematicsData data(model);
  ComputeFingertipKinematics(model, m, &data);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(3 * model.num_fingertips());
  for (int f : fingers) e.segment<3>(3 * f) = x_d.col(f) - data.p_WT.col(f);
  Eigen::VectorXd descent = data.J_hm.transpose() * e;
  *at_bound = false;
  for (int k = 0; k < model.num_motors(); ++k) {
    const bool low = m(k) <= model.motors()[k].lower && descent(k) < 0;
    const bool high = m(k) >= model.motors()[k].upper && descent(k) > 0;
    if (low || high) {
      descent(k) = 0;
      *at_bound = true;
    }
  }
  return descent.norm();
}

// Random reachable targets from random motor configurations. Every trial must reach 0.1 mm,
// except that the transpose scheme (a projected gradient method) may stop at a boundary local
// minimum: on the S5FH a distal motor at 0 is the stretched-finger singularity, where the
// gradient can point to negative flexion. Such a stop is certified (active bound, projected
// gradient ~ 0) and counted, not excused silently.
ConvergenceStats RunReachable(ClikMethod method, double gain, const std::vector<int>& fingers,
                              int trials, uint64_t seed) {
  const HandModel& model = RightHand();
  ClikOptions options;
  options.method = method;
  options.gain = gain;
  options.fingers = fingers;
  ClikController clik(model, options);
  std::mt19937_64 rng(seed);
  ConvergenceStats stats;
  for (int t = 0; t < trials; ++t) {
    // Targets inside the workspace: the tips at random motors (kept 5 % off the limits).
    const Eigen::Matrix3Xd x_d = TipsAt(model, test::RandomMotors(model, rng, 0.05));
    const Eigen::VectorXd m0 = test::RandomMotors(model, rng);
    const ClikSolveResult r = clik.Solve(m0, x_d, 200000, 1e-4);
    ++stats.trials;
    stats.max_iterations = std::max(stats.max_iterations, r.iterations);
    EXPECT_TRUE((r.m.array() >= model.motor_lower().array()).all() &&
                (r.m.array() <= model.motor_upper().array()).all());
    if (r.converged) {
      ++stats.converged;
      stats.worst_error = std::max(stats.worst_error, r.errors.max);
      continue;
    }
    bool at_bound = false;
    const double gradient = ProjectedGradient(model, fingers, r.m, x_d, &at_bound);
    const bool certified = method == ClikMethod::kTranspose && at_bound && gradient < 1e-10;
    stats.boundary_minima += certified;
    EXPECT_TRUE(certified) << "trial " << t << ": error " << r.errors.per_finger.transpose()
                           << " m after " << r.iterations << " steps, projected gradient "
                           << gradient << ", m0 " << m0.transpose() << ", m " << r.m.transpose();
  }
  EXPECT_GE(stats.converged, 0.9 * stats.trials);
  return stats;
}

void Report(const char* what, const ConvergenceStats& s) {
  std::cout << what << ": " << s.converged << "/" << s.trials << " below 0.1 mm (worst "
            << s.worst_error << " m), " << s.boundary_minima
            << " certified boundary local minima, max steps at 1 kHz " << s.max_iterations << "\n";
}

TEST(ClikTest, TransposeReachesReachableTargetsThumbIndexMiddle) {
  Report("transpose, thumb-index-middle",
         RunReachable(ClikMethod::kTranspose, 2e4, kThumbIndexMiddle, 40, 1));
}

TEST(ClikTest, TransposeReachesReachableTargetsAllFingers) {
  Report("transpose, all five", RunReachable(ClikMethod::kTranspose, 2e4, kAllFingers, 40, 2));
}

TEST(ClikTest, DampedLeastSquaresReachesReachableTargets) {
  const ConvergenceStats tim =
      RunReachable(ClikMethod::kDampedLeastSquares, 20, kThumbIndexMiddle, 40, 3);
  const ConvergenceStats all =
      RunReachable(ClikMethod::kDampedLeastSquares, 20, kAllFingers, 40, 4);
  Report("DLS, thumb-index-middle", tim);
  Report("DLS, all five", all);
  EXPECT_EQ(tim.converged, tim.trials);
  EXPECT_EQ(all.converged, all.trials);
}

// The figures in docs/hand.md: 300 random reachable targets per case, from random motors and
// from the open hand. Run with --gtest_also_run_disabled_tests --gtest_filter=*Study*.
TEST(ClikTest, DISABLED_ConvergenceStudy) {
  const HandModel& model = RightHand();
  for (ClikMethod method : {ClikMethod::kTranspose, ClikMethod::kDampedLeastSquares}) {
    for (const std::vector<int>& fingers : {kThumbIndexMiddle, kAllFingers}) {
      for (bool open_start : {false, true}) {
        ClikOptions options;
        options.method = method;
        options.gain = method == ClikMethod::kTranspose ? 2e4 : 20;
        options.fingers = fingers;
        ClikController clik(model, options);
        std::mt19937_64 rng(100);
        int converged = 0, boundary = 0;
        std::vector<int> steps;
        for (int t = 0; t < 300; ++t) {
          const Eigen::Matrix3Xd x_d = TipsAt(model, test::RandomMotors(model, rng, 0.05));
          const Eigen::VectorXd m0 =
              open_start ? Eigen::VectorXd::Zero(9) : test::RandomMotors(model, rng);
          const ClikSolveResult r = clik.Solve(m0, x_d, 200000, 1e-4);
          if (r.converged) {
            ++converged;
            steps.push_back(r.iterations);
          } else {
            bool at_bound = false;
            boundary += ProjectedGradient(model, fingers, r.m, x_d, &at_bound) < 1e-10 && at_bound;
          }
        }
        std::sort(steps.begin(), steps.end());
        std::cout << (method == ClikMethod::kTranspose ? "transpose K=2e4" : "DLS K=20 lambda=0.01")
                  << (fingers.size() == 3 ? ", thumb-index-middle" : ", all five")
                  << (open_start ? ", open-hand start" : ", random start") << ": " << converged
                  << "/300 below 0.1 mm, " << boundary << " boundary local minima, steps median "
                  << (steps.empty() ? 0 : steps[steps.size() / 2]) << " / 95% "
                  << (steps.empty() ? 0 : steps[steps.size() * 95 / 100]) << " / max "
                  << (steps.empty() ? 0 : steps.back()) << " at 1 kHz\n";
      }
    }
  }
}

// Unreachable targets: CLIK must end at the least-error configuration within the motor limits.
// The reference is NLopt's BOBYQA (derivative-free, so independent of J_hm) from several starts.
TEST(ClikTest, UnreachableTargetsMatchNloptOptimum) {
  const HandModel& model = RightHand();
  ClikOptions options;
  options.fingers = kThumbIndexMiddle;
  ClikController clik(model, options);
  std::mt19937_64 rng(4);
  const int nm = model.num_motors();
  const Eigen::VectorXd lo = model.motor_lower(), hi = model.motor_upper();
  const std::vector<double> lower(lo.data(), lo.data() + nm), upper(hi.data(), hi.data() + nm);
  for (int trial = 0; trial < 8; ++trial) {
    Eigen::Matrix3Xd x_d = TipsAt(model, test::RandomMotors(model, rng));
    for (int f : kThumbIndexMiddle) {
      x_d.col(f) += 0.03 * Eigen::Vector3d::Random().normalized();  // 3 cm off the workspace
    }
    const ClikSolveResult r = clik.Solve(test::RandomMotors(model, rng), x_d, 400000, 1e-9);
    const double clik_cost = Cost(model, kThumbIndexMiddle, r.m, x_d);

    struct Problem {
      const HandModel* model;
      const Eigen::Matrix3Xd* x_d;
    } problem{&model, &x_d};
    double best = std::numeric_limits<double>::infinity();
    for (int start = 0; start < 6; ++start) {
      nlopt::opt opt(nlopt::LN_BOBYQA, nm);
      opt.set_lower_bounds(lower);
      opt.set_upper_bounds(upper);
      opt.set_min_objective(
          [](const std::vector<double>& x, std::vector<double>&, void* data) {
            const auto* p = static_cast<const Problem*>(data);
            return Cost(*p->model, kThumbIndexMiddle,
                        Eigen::Map<const Eigen::VectorXd>(x.data(), x.size()), *p->x_d);
          },
          &problem);
      opt.set_xtol_abs(1e-10);
      opt.set_ftol_abs(1e-16);
      opt.set_maxeval(20000);
      const Eigen::VectorXd m0 = test::RandomMotors(model, rng);
      std::vector<double> x(m0.data(), m0.data() + nm);
      double value = 0;
      try {
        opt.optimize(x, value);
      } catch (const nlopt::roundoff_limited&) {
        value = opt.last_optimum_value();
      }
      best = std::min(best, value);
    }
    std::cout << "unreachable trial " << trial << ": CLIK residual " << std::sqrt(clik_cost)
              << " m (per finger " << r.errors.per_finger.transpose() << ", centroid "
              << r.errors.centroid << "), NLopt best " << std::sqrt(best) << " m, " << r.iterations
              << " steps\n";
    EXPECT_LE(clik_cost, best * (1 + 1e-4) + 1e-10) << "trial " << trial;
    EXPECT_GT(r.errors.max, 1e-3);  // really unreachable
  }
}

TEST(ClikTest, ErrorTermsPerFingerAndCentroid) {
  const HandModel& model = RightHand();
  ClikOptions options;
  options.fingers = {0, 2};
  ClikController clik(model, options);
  const Eigen::VectorXd m = Eigen::VectorXd::Constant(9, 0.2);
  Eigen::Matrix3Xd x_d = TipsAt(model, m);
  x_d.col(0) += Eigen::Vector3d(0.003, 0, 0);
  x_d.col(2) += Eigen::Vector3d(-0.001, 0.004, 0);
  x_d.col(1) += Eigen::Vector3d(1, 1, 1);  // not controlled: ignored
  Eigen::VectorXd next(9);
  clik.Step(m, x_d, next);
  EXPECT_NEAR(clik.errors().per_finger(0), 0.003, 1e-12);
  EXPECT_NEAR(clik.errors().per_finger(1), std::sqrt(0.001 * 0.001 + 0.004 * 0.004), 1e-12);
  EXPECT_NEAR(clik.errors().centroid, Eigen::Vector3d(0.002, 0.004, 0).norm() / 2, 1e-12);
  EXPECT_NEAR(clik.errors().max, std::sqrt(0.000017), 1e-12);
}

TEST(ClikTest, UncontrolledFingersHoldAndLimitsAreEnforced) {
  const HandModel& model = RightHand();
  ClikOptions options;
  options.fingers = {2};  // middle only: motors 4 and 5
  options.gain = 1e7;     // huge gain: the velocity limit must bind
  options.velocity_limit = Eigen::VectorXd::Constant(9, 0.5);
  options.upper = model.motor_upper();
  options.upper(5) = 0.3;
  ClikController clik(model, options);
  Eigen::VectorXd m = Eigen::VectorXd::Constant(9, 0.25);
  Eigen::Matrix3Xd x_d = TipsAt(model, Eigen::VectorXd::Constant(9, 0.7));  // far, beyond 0.3
  Eigen::VectorXd next(9);
  clik.Step(m, x_d, next);
  const double initial_error = clik.errors().max;
  for (int step = 0; step < 3000; ++step) {
    clik.Step(m, x_d, next);
    EXPECT_LE((next - m).cwiseAbs().maxCoeff(), 0.5 / 1000 + 1e-15);
    for (int k : {0, 1, 2, 3, 6, 7, 8}) EXPECT_EQ(next(k), 0.25) << "motor " << k;
    m = next;
  }
  EXPECT_DOUBLE_EQ(m(5), 0.3);  // held at the tightened upper limit
  clik.Step(m, x_d, next);
  EXPECT_LT(clik.errors().max, 0.5 * initial_error);  // the distal joint makes up what it can
}

TEST(ClikTest, RateSetsTheIntegrationStep) {
  const HandModel& model = RightHand();
  ClikOptions slow, fast;
  slow.fingers = fast.fingers = {1};
  slow.rate = 100;
  fast.rate = 1000;
  slow.velocity_limit = fast.velocity_limit = Eigen::VectorXd::Constant(9, 100);
  ClikController a(model, slow), b(model, fast);
  const Eigen::VectorXd m = Eigen::VectorXd::Constant(9, 0.3);
  const Eigen::Matrix3Xd x_d = TipsAt(model, Eigen::VectorXd::Constant(9, 0.31));
  Eigen::VectorXd na(9), nb(9);
  a.Step(m, x_d, na);
  b.Step(m, x_d, nb);
  EXPECT_TRUE((na - m).isApprox(10 * (nb - m), 1e-12));
  EXPECT_TRUE(a.motor_velocity().isApprox(b.motor_velocity(), 1e-12));
}

TEST(ClikTest, RefusesBadOptions) {
  const HandModel& model = RightHand();
  auto error_of = [&](ClikOptions o) -> std::string {
    try {
      ClikController c(model, o);
    } catch (const core::InputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  ClikOptions o;
  o.fingers = {0};
  EXPECT_EQ(error_of(o), "(no error)");
  ClikOptions bad = o;
  bad.rate = 0;
  EXPECT_THAT(error_of(bad), ::testing::HasSubstr("rate = 0 Hz must be > 0"));
  bad = o;
  bad.gain = -1;
  EXPECT_THAT(error_of(bad), ::testing::HasSubstr("gain = -1 must be > 0"));
  bad = o;
  bad.method = ClikMethod::kDampedLeastSquares;
  bad.damping = 0;
  EXPECT_THAT(error_of(bad), ::testing::HasSubstr("damping = 0 m/rad must be > 0"));
  bad = o;
  bad.fingers = {};
  EXPECT_THAT(error_of(bad), ::testing::HasSubstr("fingers is empty"));
  bad.fingers = {5};
  EXPECT_THAT(error_of(bad), ::testing::HasSubstr("finger index 5 out of range [0, 5)"));
  bad.fingers = {1, 1};
  EXPECT_THAT(error_of(bad), ::testing::HasSubstr("finger 'index' listed twice"));
  bad = o;
  bad.velocity_limit = Eigen::VectorXd::Ones(3);
  EXPECT_THAT(error_of(bad), ::testing::HasSubstr("velocity_limit has size 3, expected 9"));
  bad.velocity_limit = Eigen::VectorXd::Zero(9);
  EXPECT_THAT(
      error_of(bad),
      ::testing::HasSubstr("motor 'Right_Hand_Thumb_Flexion': velocity_limit 0 rad/s must be > 0"));
  ClikController clik(model, o);
  Eigen::Matrix3Xd x_d = Eigen::Matrix3Xd::Zero(3, 5);
  x_d(0, 0) = std::nan("");
  Eigen::VectorXd next(9);
  try {
    clik.Step(Eigen::VectorXd::Zero(9), x_d, next);
    FAIL();
  } catch (const core::InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("target of finger 'thumb' is not finite"));
  }
}

}  // namespace
}  // namespace pliant::hand

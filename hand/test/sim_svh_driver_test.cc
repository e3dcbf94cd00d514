#include "pliant/hand/sim_svh_driver.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hand_test_util.h"
#include "pliant/core/error.h"
#include "pliant/hand/clik.h"
#include "pliant/hand/s5fh.h"

namespace pliant::hand {
namespace {

Eigen::VectorXd Read(HandDriver& driver) {
  Eigen::VectorXd v(driver.num_channels());
  driver.ReadPositions(v);
  return v;
}

TEST(SimulatedSvhDriverTest, DefaultsAreTheSvhChannels) {
  SimulatedSvhDriver driver;
  ASSERT_EQ(driver.num_channels(), 9);
  EXPECT_EQ(driver.channel_names()[0], "Thumb_Flexion");
  EXPECT_EQ(driver.channel_names()[8], "Finger_Spread");
  EXPECT_EQ(driver.lower(3), 0.0);
  EXPECT_EQ(driver.upper(3), 0.8);
  EXPECT_EQ(driver.upper(8), 0.58);
  EXPECT_TRUE(Read(driver).isZero());
}

TEST(SimulatedSvhDriverTest, StepResponseIsFirstOrder) {
  SimulatedSvhDriverOptions options;
  options.time_constant = Eigen::VectorXd::LinSpaced(9, 0.02, 0.1);
  SimulatedSvhDriver driver(options);
  Eigen::VectorXd target(9);
  for (int c = 0; c < 9; ++c) target(c) = 0.5 * driver.upper(c);
  EXPECT_EQ(driver.CommandPositions(target), 0);
  const double dt = 1e-3;
  for (int step = 1; step <= 300; ++step) {
    driver.Update(dt);
    const double t = step * dt;
    for (int c = 0; c < 9; ++c) {
      const double expected = target(c) * (1 - std::exp(-t / options.time_constant(c)));
      ASSERT_NEAR(driver.true_positions()(c), expected, 1e-12) << "t " << t << " channel " << c;
    }
  }
  EXPECT_TRUE(Read(driver).isApprox(driver.true_positions()));  // no noise: encoder exact
  EXPECT_NEAR(driver.time(), 0.3, 1e-12);
}

TEST(SimulatedSvhDriverTest, ExactForAnyStepSize) {
  SimulatedSvhDriver a, b;
  const Eigen::VectorXd target = Eigen::VectorXd::Constant(9, 0.4);
  a.CommandPositions(target);
  b.CommandPositions(target);
  for (int i = 0; i < 100; ++i) a.Update(1e-3);
  b.Update(0.1);
  EXPECT_LT((a.true_positions() - b.true_positions()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SimulatedSvhDriverTest, DelayShiftsTheResponse) {
  SimulatedSvhDriverOptions options;
  options.command_delay = 0.0125;  // not a multiple of the update step: the step is split
  options.time_constant = Eigen::VectorXd::Constant(1, 0.04);
  SimulatedSvhDriver driver(options);
  const Eigen::VectorXd target = Eigen::VectorXd::Constant(9, 0.3);
  driver.CommandPositions(target);
  for (int step = 1; step <= 200; ++step) {
    driver.Update(1e-3);
    const double t = step * 1e-3;
    const double expected = t < 0.0125 ? 0.0 : 0.3 * (1 - std::exp(-(t - 0.0125) / 0.04));
    ASSERT_NEAR(driver.true_positions()(0), expected, 1e-12) << "t " << t;
  }
}

TEST(SimulatedSvhDriverTest, RejectsOutOfRangeTargetsLikeTheFirmware) {
  SimulatedSvhDriver driver;
  Eigen::VectorXd target = Eigen::VectorXd::Constant(9, 0.2);
  EXPECT_EQ(driver.CommandPositions(target), 0);
  target(3) = 0.81;   // above the 0.8 rad range of Index_Finger_Proximal
  target(5) = -0.01;  // below 0
  target(6) = std::nan("");
  target(0) = 0.5;
  EXPECT_EQ(driver.CommandPositions(target), 3);
  EXPECT_EQ(driver.active_targets()(3), 0.2);
  EXPECT_EQ(driver.active_targets()(5), 0.2);
  EXPECT_EQ(driver.active_targets()(6), 0.2);
  EXPECT_EQ(driver.active_targets()(0), 0.5);
}

TEST(SimulatedSvhDriverTest, NoiseIsSeededAndHasTheRequestedSpread) {
  SimulatedSvhDriverOptions options;
  options.noise_stddev = 1e-3;
  options.seed = 42;
  options.initial_positions = Eigen::VectorXd::Constant(9, 0.3);
  SimulatedSvhDriver a(options), b(options);
  options.seed = 43;
  SimulatedSvhDriver c(options);
  const int n = 20000;
  double sum = 0, sum2 = 0;
  bool differs = false;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd ra = Read(a), rb = Read(b), rc = Read(c);
    ASSERT_TRUE(ra == rb);
    differs |= ra != rc;
    sum += ra(2) - 0.3;
    sum2 += (ra(2) - 0.3) * (ra(2) - 0.3);
  }
  EXPECT_TRUE(differs);
  const double mean = sum / n, stddev = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0, 4 * 1e-3 / std::sqrt(n));
  EXPECT_NEAR(stddev, 1e-3, 0.03e-3);
  // Readings near 0 are clamped to the range, as the SVH library clamps negative ones.
  options.initial_positions = Eigen::VectorXd::Zero(9);
  SimulatedSvhDriver zero(options);
  for (int i = 0; i < 100; ++i) EXPECT_GE(Read(zero).minCoeff(), 0.0);
}

TEST(SimulatedSvhDriverTest, RefusesBadOptionsAndCalls) {
  auto error_of = [](const std::function<void()>& f) -> std::string {
    try {
      f();
    } catch (const core::InputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  SimulatedSvhDriverOptions o;
  o.time_constant = Eigen::VectorXd::Constant(1, 0);
  EXPECT_THAT(error_of([&] { SimulatedSvhDriver d(o); }),
              ::testing::HasSubstr("channel 'Thumb_Flexion': time_constant 0 s must be > 0"));
  o = {};
  o.time_constant = Eigen::VectorXd::Ones(4);
  EXPECT_THAT(error_of([&] { SimulatedSvhDriver d(o); }),
              ::testing::HasSubstr("time_constant has size 4, expected 9 (one per channel) or 1"));
  o = {};
  o.command_delay = -1;
  EXPECT_THAT(error_of([&] { SimulatedSvhDriver d(o); }),
              ::testing::HasSubstr("command_delay = -1 s must be >= 0"));
  o = {};
  o.noise_stddev = -0.1;
  EXPECT_THAT(error_of([&] { SimulatedSvhDriver d(o); }),
              ::testing::HasSubstr("noise_stddev = -0.1 rad must be >= 0"));
  o = {};
  o.initial_positions = Eigen::VectorXd::Constant(9, 2.0);
  EXPECT_THAT(
      error_of([&] { SimulatedSvhDriver d(o); }),
      ::testing::HasSubstr("channel 'Thumb_Flexion': initial position 2 outside [0, 0.97]"));
  SimulatedSvhDriver d;
  EXPECT_THAT(error_of([&] { d.CommandPositions(Eigen::VectorXd::Zero(3)); }),
              ::testing::HasSubstr("3 targets, expected 9"));
  EXPECT_THAT(error_of([&] { d.Update(0); }), ::testing::HasSubstr("dt = 0 s must be > 0"));
}

// The whole loop: CLIK at 1 kHz reads the (noisy, lagging) encoders, commands the driver.
TEST(SimulatedSvhDriverTest, ClosedLoopClikReachesTargets) {
  const HandModel& model = test::RightHand();
  SimulatedSvhDriverOptions options;
  options.time_constant = Eigen::VectorXd::Constant(1, 0.03);
  options.noise_stddev = 1e-5;
  options.command_delay = 0.002;
  options.seed = 1;
  SimulatedSvhDriver driver(options);
  ClikOptions clik_options;
  clik_options.fingers = {0, 1, 2};
  clik_options.method = ClikMethod::kDampedLeastSquares;
  clik_options.gain = 10;
  clik_options.upper = model.motor_upper().cwiseMin(
      Eigen::Map<const Eigen::VectorXd>(s5fh::kChannelRange.data(), 9));  // the driver's range
  ClikController clik(model, clik_options);
  KinematicsData data(model);
  const Eigen::VectorXd m_goal = Eigen::VectorXd::Constant(9, 0.4);
  SetMotorPositions(model, m_goal, &data);
  ComputeForwardKinematics(model, &data);
  const Eigen::Matrix3Xd x_d = data.p_WT;
  Eigen::VectorXd measured(9), command = Eigen::VectorXd::Zero(9), next(9);
  for (int step = 0; step < 4000; ++step) {
    driver.ReadPositions(measured);
    clik.Step(measured, command, x_d, next);
    command = next;
    ASSERT_EQ(driver.CommandPositions(command), 0);
    driver.Update(1e-3);
  }
  EXPECT_LT(clik.errors().max, 1e-4) << clik.errors().per_finger.transpose();
}

}  // namespace
}  // namespace pliant::hand

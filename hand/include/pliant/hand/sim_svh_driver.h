// A simulated SCHUNK SVH driver: per-channel first-order position dynamics
//
//     τ_c dθ_c/dt = r_c(t − d) − θ_c,
//
// with r_c the commanded target, d the command delay (transport latency) and τ_c the channel
// time constant. Commands are piecewise constant, so Update integrates exactly:
// θ(t + h) = r + (θ(t) − r) e^{−h/τ}, splitting the step where a delayed command takes effect.
// The encoder reads θ + n, n ~ N(0, σ²) from a seeded generator, clamped to the channel's
// lower bound (the SVH library clamps negative readings to 0).
//
// Defaults: the 9 SVH channels [0, range_rad] (SVHFingerManager default home settings), no
// noise, no delay, τ = 0.05 s for every channel. The time constant is an assumption (the SVH
// position controller's response is not documented in the driver sources); set it from
// measurements of the real hand.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <random>
#include <string>
#include <vector>

#include "pliant/hand/hand_driver.h"

namespace pliant::hand {

struct SimulatedSvhDriverOptions {
  /// Channel names and ranges; empty means the 9 SVH channels and their driver ranges.
  std::vector<std::string> channel_names;
  Eigen::VectorXd lower, upper;  ///< rad
  /// τ per channel (s, > 0); size 1 applies to every channel.
  Eigen::VectorXd time_constant = Eigen::VectorXd::Constant(1, 0.05);
  double command_delay = 0;  ///< s, >= 0
  double noise_stddev = 0;   ///< rad, >= 0
  std::uint64_t seed = 0;    ///< noise generator seed
  /// Start positions (rad); empty means lower (the open hand after homing).
  Eigen::VectorXd initial_positions;
};

class SimulatedSvhDriver final : public HandDriver {
 public:
  /// Throws InputError naming the bad option.
  explicit SimulatedSvhDriver(SimulatedSvhDriverOptions options = {});

  int num_channels() const override { return static_cast<int>(names_.size()); }
  const std::vector<std::string>& channel_names() const override { return names_; }
  double lower(int channel) const override { return lower_(channel); }
  double upper(int channel) const override { return upper_(channel); }
  int CommandPositions(const Eigen::Ref<const Eigen::VectorXd>& targets) override;
  void ReadPositions(Eigen::Ref<Eigen::VectorXd> positions) override;
  void Update(double dt) override;
  double time() const override { return time_; }

  /// The noiseless motor positions θ (rad) and the targets in effect r (rad).
  const Eigen::VectorXd& true_positions() const { return position_; }
  const Eigen::VectorXd& active_targets() const { return target_; }

 private:
  void Advance(double h);

  std::vector<std::string> names_;
  Eigen::VectorXd lower_, upper_, tau_;
  double delay_;
  double noise_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Eigen::VectorXd position_, target_, last_commanded_;
  struct Pending {
    double time;
    Eigen::VectorXd targets;
  };
  std::deque<Pending> pending_;
  double time_ = 0;
};

}  // namespace pliant::hand

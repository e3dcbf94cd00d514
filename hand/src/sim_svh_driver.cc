#include "pliant/hand/sim_svh_driver.h"

#include <algorithm>
#include <cmath>

#include "pliant/core/error.h"
#include "pliant/hand/s5fh.h"

namespace pliant::hand {
namespace {
using core::SourceLocation;
}  // namespace

SimulatedSvhDriver::SimulatedSvhDriver(SimulatedSvhDriverOptions options)
    : delay_(options.command_delay), noise_(options.noise_stddev), rng_(options.seed) {
  const SourceLocation here{};
  if (options.channel_names.empty()) {
    for (std::string_view name : s5fh::kChannelNames) names_.emplace_back(name);
    if (options.lower.size() == 0) options.lower = Eigen::VectorXd::Zero(s5fh::kNumChannels);
    if (options.upper.size() == 0) {
      options.upper =
          Eigen::Map<const Eigen::VectorXd>(s5fh::kChannelRange.data(), s5fh::kNumChannels);
    }
  } else {
    names_ = options.channel_names;
  }
  const int n = num_channels();
  auto check_size = [&](const Eigen::VectorXd& v, const char* field, bool allow_one) {
    PLIANT_CHECK_INPUT(v.size() == n || (allow_one && v.size() == 1), here,
                       "SimulatedSvhDriver: ", field, " has size ", v.size(), ", expected ", n,
                       " (one per channel)", allow_one ? " or 1" : "");
  };
  check_size(options.lower, "lower", false);
  check_size(options.upper, "upper", false);
  check_size(options.time_constant, "time_constant", true);
  lower_ = options.lower;
  upper_ = options.upper;
  tau_ = options.time_constant.size() == 1 ? Eigen::VectorXd::Constant(n, options.time_constant(0))
                                           : options.time_constant;
  for (int c = 0; c < n; ++c) {
    PLIANT_CHECK_INPUT(lower_(c) <= upper_(c), here, "SimulatedSvhDriver: channel '", names_[c],
                       "': lower ", lower_(c), " > upper ", upper_(c));
    PLIANT_CHECK_INPUT(std::isfinite(tau_(c)) && tau_(c) > 0, here, "SimulatedSvhDriver: channel '",
                       names_[c], "': time_constant ", tau_(c), " s must be > 0");
  }
  PLIANT_CHECK_INPUT(std::isfinite(delay_) && delay_ >= 0, here,
                     "SimulatedSvhDriver: command_delay = ", delay_, " s must be >= 0");
  PLIANT_CHECK_INPUT(std::isfinite(noise_) && noise_ >= 0, here,
                     "SimulatedSvhDriver: noise_stddev = ", noise_, " rad must be >= 0");
  if (options.initial_positions.size() == 0) {
    position_ = lower_;
  } else {
    check_size(options.initial_positions, "initial_positions", false);
    position_ = options.initial_positions;
    for (int c = 0; c < n; ++c) {
      PLIANT_CHECK_INPUT(position_(c) >= lower_(c) && position_(c) <= upper_(c), here,
                         "SimulatedSvhDriver: channel '", names_[c], "': initial position ",
                         position_(c), " outside [", lower_(c), ", ", upper_(c), "]");
    }
  }
  target_ = position_;
  last_commanded_ = position_;
}

int SimulatedSvhDriver::CommandPositions(const Eigen::Ref<const Eigen::VectorXd>& targets) {
  PLIANT_CHECK_INPUT(targets.size() == num_channels(), SourceLocation{},
                     "SimulatedSvhDriver::CommandPositions: ", targets.size(),
                     " targets, expected ", num_channels(), " (one per channel)");
  int rejected = 0;
  for (int c = 0; c < num_channels(); ++c) {
    const double r = targets(c);
    if (std::isfinite(r) && r >= lower_(c) && r <= upper_(c)) {
      last_commanded_(c) = r;
    } else {
      ++rejected;
    }
  }
  if (delay_ == 0) {
    target_ = last_commanded_;
  } else {
    pending_.push_back(Pending{time_ + delay_, last_commanded_});
  }
  return rejected;
}

void SimulatedSvhDriver::ReadPositions(Eigen::Ref<Eigen::VectorXd> positions) {
  PLIANT_CHECK_INPUT(positions.size() == num_channels(), SourceLocation{},
                     "SimulatedSvhDriver::ReadPositions: output has size ", positions.size(),
                     ", expected ", num_channels());
  for (int c = 0; c < num_channels(); ++c) {
    const double noise = noise_ > 0 ? noise_ * normal_(rng_) : 0.0;
    positions(c) = std::max(lower_(c), position_(c) + noise);
  }
}

void SimulatedSvhDriver::Advance(double h) {
  if (h <= 0) return;
  for (int c = 0; c < num_channels(); ++c) {
    position_(c) = target_(c) + (position_(c) - target_(c)) * std::exp(-h / tau_(c));
  }
  time_ += h;
}

void SimulatedSvhDriver::Update(double dt) {
  PLIANT_CHECK_INPUT(std::isfinite(dt) && dt > 0, SourceLocation{},
                     "SimulatedSvhDriver::Update: dt = ", dt, " s must be > 0");
  const double end = time_ + dt;
  while (!pending_.empty() && pending_.front().time <= end) {
    Advance(pending_.front().time - time_);
    target_ = pending_.front().targets;
    pending_.pop_front();
  }
  Advance(end - time_);
  time_ = end;  // no drift from summing the split intervals
}

}  // namespace pliant::hand

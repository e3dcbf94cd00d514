// The interface between the controllers and a hand: position commands in, encoder positions
// out, per motor channel. The simulated SVH driver (sim_svh_driver.h) implements it now; the
// bridge to the real SCHUNK hand (schunk_svh_library) must fit it later.
//
// Units: radians, seconds. Channel c accepts targets in [lower(c), upper(c)]; like the SVH
// firmware (SVHFingerManager::isInsideBounds) a target outside that range, or not finite, is
// rejected and the channel keeps its previous target.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace pliant::hand {

class HandDriver {
 public:
  virtual ~HandDriver() = default;

  virtual int num_channels() const = 0;
  virtual const std::vector<std::string>& channel_names() const = 0;
  virtual double lower(int channel) const = 0;  ///< rad
  virtual double upper(int channel) const = 0;  ///< rad

  /// Sends position targets (num_channels values, rad). Returns how many channels rejected
  /// their target (out of range or not finite); those keep the previous one.
  virtual int CommandPositions(const Eigen::Ref<const Eigen::VectorXd>& targets) = 0;
  /// The latest encoder positions (num_channels values, rad).
  virtual void ReadPositions(Eigen::Ref<Eigen::VectorXd> positions) = 0;
  /// Advances the driver by dt > 0 seconds: a real driver services its link, the simulated one
  /// integrates its motor dynamics.
  virtual void Update(double dt) = 0;
  /// Driver time, s, since construction.
  virtual double time() const = 0;
};

}  // namespace pliant::hand

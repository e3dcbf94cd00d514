// Scene components of the hand plugin (`<RequiredPlugin name="hand"/>`):
//
//   <SchunkHand name="hand" side="right" motorPositions="0 0 0 0 0 0 0 0 0"/>
//   <FingertipTargets name="targets" fingers="thumb index middle"
//                     positions="-0.05 0.05 0.15  -0.02 0.03 0.18  0 0.03 0.18"/>
//   <CLIKController name="clik" hand="@hand" targets="@targets" rate="1000" gain="20000"/>
//
// SchunkHand holds the constant HandModel (URDF) and the motor positions (state), and exposes the
// fingertip positions, joint positions and link poses as output fields (and in C++ through
// model() / kinematics() for linked components). FingertipTargets holds the desired fingertip
// positions x_d of the fingers in contact (link `positions` to the inverse FEM's output).
// CLIKController runs the CLIK of clik.h at its own rate inside each scene step and writes the
// hand's motor positions, optionally through a simulated SVH driver (lag, delay, noise).
// Units: metres, radians, seconds.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/hand/clik.h"
#include "pliant/hand/hand_model.h"
#include "pliant/hand/kinematics.h"
#include "pliant/hand/sim_svh_driver.h"

namespace pliant::hand {

using core::FieldKind;
using core::Vec3;

PLIANT_ENUM(HandSide, right, left);
PLIANT_ENUM(HandNaming, s5fh, generic);
PLIANT_ENUM(ClikScheme, transpose, dls);

class SchunkHand final : public core::Component, public core::StateContainer {
 public:
  PLIANT_FIELD(std::string, urdf, "", "",
               "URDF file of the hand, relative to the scene file; empty: the S5FH shipped in "
               "hand/data/s5fh (s5fh.urdf or s5fh_left.urdf by `side`)");
  PLIANT_FIELD(HandSide, side, HandSide::right, "",
               "Which S5FH (joint prefix Right_Hand_ or Left_Hand_) when naming = s5fh");
  PLIANT_FIELD(HandNaming, naming, HandNaming::s5fh, "",
               "s5fh: motors in SVH driver channel order and fingertips thumb, index, middle, "
               "ring, pinky; generic: URDF document order and one fingertip per leaf link");
  PLIANT_FIELD(std::vector<Vec3>, fingertipPoints, {}, "m",
               "Fingertip point in each distal link frame (one per fingertip); empty: the mesh "
               "tip along the link's +x axis");
  PLIANT_FIELD(bool, tightenMotorLimits, false, "",
               "Narrow the motor ranges so every coupled joint stays within its URDF limit");
  PLIANT_FIELD(std::vector<double>, motorPositions, {}, "rad",
               "Motor positions m (state), one per motor; empty: all at their lower limit",
               .kind = FieldKind::kState);
  PLIANT_FIELD(std::vector<std::string>, fingertipNames, {}, "",
               "Output: the fingertip names, in the order of fingertipPositions",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, fingertipPositions, {}, "m",
               "Output: fingertip positions x_e in the hand root frame",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<double>, jointPositions, {}, "rad",
               "Output: joint positions q = S_m m + q_0 (URDF movable joints in document order)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, linkPositions, {}, "m",
               "Output: origin of every link frame (URDF link order), for drawing the meshes",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<double>, linkRotations, {}, "",
               "Output: rotation of every link frame, 9 numbers per link (row-major R_WL)",
               .kind = FieldKind::kOutput);

  void Init() override;
  void Reset() override;
  void Reinit() override { Init(); }
  void OnEndStep(const core::StepContext&) override { Refresh(); }
  /// The fingertips (what --dump-state records).
  std::span<const Eigen::Vector3d> CurrentPositions() const override {
    return fingertipPositions.value();
  }

  /// Loads the model if Init has not run yet (linked components call it from their Init).
  void EnsureInitialized();
  const HandModel& model() const { return *model_; }
  const KinematicsData& kinematics() const { return *data_; }
  /// Sets the motor positions (n_m values, rad) and recomputes every output.
  void SetMotorPositions(const Eigen::Ref<const Eigen::VectorXd>& m);
  Eigen::VectorXd motor_positions() const;
  /// Incremented whenever the model is (re)loaded; references into the old one are stale.
  std::uint64_t model_generation() const { return model_generation_; }

 private:
  void Refresh();  // recompute the outputs from motorPositions
  std::unique_ptr<HandModel> model_;
  std::unique_ptr<KinematicsData> data_;
  std::uint64_t refreshed_version_ = 0;
  std::uint64_t model_generation_ = 0;
};

class FingertipTargets final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<std::string>, fingers, {}, "",
               "Fingers in contact, by fingertip name (for the S5FH: thumb index middle ring "
               "pinky)",
               .required = true);
  PLIANT_FIELD(std::vector<Vec3>, positions, {}, "m",
               "Desired fingertip positions x_d in the hand root frame, one per finger",
               .required = true);

  void Init() override;
};

/// Motor positions linearly interpolated in time between waypoints and held outside them, set
/// on a hand at the start of every step (the positions at its end, where the solvers of the step
/// solve for): a hand closing by its motors without a controller. List it before the
/// components that read the hand's link poses in their own step start (contact responses).
class MotorTrajectory final : public core::Component {
 public:
  PLIANT_LINK(SchunkHand, hand, "The hand whose motors it sets", .required = true);
  PLIANT_FIELD(std::vector<double>, times, {}, "s", "Waypoint times, strictly increasing",
               .required = true);
  PLIANT_FIELD(std::vector<double>, positions, {}, "rad",
               "Motor positions of every waypoint, time-major: motors x times values, each "
               "within its motor's limits", .required = true);

  void Init() override;
  void Reinit() override { Init(); }
  void Reset() override;
  void OnBeginStep(const core::StepContext& context) override;
  /// The interpolated motor positions at time t (s).
  Eigen::VectorXd At(double t) const;
};

class CLIKController final : public core::Component, public core::Solver {
 public:
  PLIANT_LINK(SchunkHand, hand, "The hand whose motors are driven", .required = true);
  PLIANT_LINK(FingertipTargets, targets, "Desired positions of the fingers in contact",
              .required = true);
  PLIANT_FIELD(ClikScheme, method, ClikScheme::transpose, "",
               "transpose: m_dot = K J_hm^T e (the paper); dls: damped least squares");
  PLIANT_FIELD(double, rate, 1000.0, "Hz", "CLIK integration rate (steps per second)", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(double, gain, 2.0e4, "rad^2/(m^2 s) (transpose) or 1/s (dls)", "CLIK gain K",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, damping, 0.01, "m/rad", "Damping lambda of the dls method", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(std::vector<double>, lowerLimits, {}, "rad",
               "Motor lower limits, one per motor; empty: the URDF limits");
  PLIANT_FIELD(std::vector<double>, upperLimits, {}, "rad",
               "Motor upper limits, one per motor; empty: the URDF limits");
  PLIANT_FIELD(std::vector<double>, velocityLimits, {}, "rad/s",
               "Motor velocity limits, one per motor; empty: the URDF velocity limits");
  PLIANT_FIELD(double, driverTimeConstant, 0.0, "s",
               "First-order motor lag of a simulated SVH driver between the commands and the "
               "hand; 0: ideal motors (the hand follows the commands)",
               .min = 0.0);
  PLIANT_FIELD(double, driverDelay, 0.0, "s", "Command delay of the simulated driver", .min = 0.0);
  PLIANT_FIELD(double, encoderNoise, 0.0, "rad",
               "Standard deviation of the simulated encoder noise (fed back to the CLIK)",
               .min = 0.0);
  PLIANT_FIELD(int, seed, 0, "", "Seed of the encoder noise", .min = 0.0);
  PLIANT_FIELD(std::vector<double>, fingerErrors, {}, "m",
               "Output: |x_d - x_e| per finger in contact (the paper's error terms)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, centroidError, 0.0, "m",
               "Output: |mean x_d - mean x_e| over the fingers in contact",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, maxError, 0.0, "m", "Output: largest per-finger error",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<double>, motorCommands, {}, "rad", "Output: the last motor command",
               .kind = FieldKind::kOutput);

  void Init() override;
  void Reset() override;
  void Reinit() override { Init(); }
  void Solve(const core::StepContext& context) override;

 private:
  void Tick();
  void UpdateOutputs();
  std::unique_ptr<ClikController> clik_;
  std::unique_ptr<SimulatedSvhDriver> driver_;
  std::vector<int> fingers_;
  Eigen::Matrix3Xd x_d_;
  Eigen::VectorXd command_, measured_, next_;
  std::int64_t ticks_ = 0;
  std::uint64_t model_generation_ = 0;
};

}  // namespace pliant::hand

// HarmonicOscillator: points of mass m, each tied to its rest position by a spring of
// stiffness k with viscous damping c, optionally under the node's gravity:
//   m x'' = -k (x - x_rest) - c x' + m g
// integrated with the implicit midpoint rule (second order, unconditionally stable, and
// energy-conserving when c = 0). It is a Solver and a StateContainer, so `pliant run` steps it
// and `--dump-state` records it.
#pragma once

#include <vector>

#include "pliant/core/component.h"

namespace pliant::example {

using pliant::core::FieldKind;
using pliant::core::Vec3;

class HarmonicOscillator final : public core::Component,
                                 public core::Solver,
                                 public core::StateContainer {
 public:
  PLIANT_FIELD(std::vector<Vec3>, restPositions, {}, "m", "Anchor of each point's spring",
               .required = true);
  PLIANT_FIELD(std::vector<Vec3>, positions, {}, "m",
               "Positions (state); default: the rest positions", .kind = FieldKind::kState);
  PLIANT_FIELD(std::vector<Vec3>, velocities, {}, "m/s",
               "Velocities (state); default: zero", .kind = FieldKind::kState);
  PLIANT_FIELD(double, mass, 1.0, "kg", "Mass of each point", .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, stiffness, 100.0, "N/m", "Spring stiffness k", .min = 0.0);
  PLIANT_FIELD(double, damping, 0.0, "N s/m", "Viscous damping c", .min = 0.0);
  PLIANT_FIELD(bool, useGravity, false, "", "Apply the node's gravity to the points");
  PLIANT_FIELD(double, energy, 0.0, "J", "Output: kinetic + spring energy (no gravity term)",
               .kind = FieldKind::kOutput);

  void Init() override;
  void Solve(const core::StepContext& context) override;
  std::span<const Eigen::Vector3d> CurrentPositions() const override {
    return positions.value();
  }
  bool SetCurrentPositions(std::span<const Eigen::Vector3d> p) override {
    positions.set(std::vector<Vec3>(p.begin(), p.end()));
    return true;
  }

 private:
  void UpdateEnergy();
};

}  // namespace pliant::example

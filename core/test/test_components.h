// Small components used by the core tests (registered under the plugin name "test").
#pragma once

#include <cmath>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/core/node.h"
#include "pliant/core/registry.h"

namespace pliant::core::testing {

PLIANT_ENUM(Shape, sphere, box, cylinder);

/// A solver that records when it was called and advances a chaotic state (logistic map), so
/// that any difference in call order or state handling shows in its value.
class Recorder final : public Component, public Solver, public StateContainer {
 public:
  PLIANT_FIELD(double, value, 0.3, "", "Logistic-map state in (0, 1)", .min = 0.0, .max = 1.0,
               .kind = FieldKind::kState);
  PLIANT_FIELD(int, count, 0, "", "Solve calls", .kind = FieldKind::kState);
  PLIANT_FIELD(std::vector<double>, times, {}, "s", "Start time of each Solve",
               .kind = FieldKind::kState);
  PLIANT_FIELD(std::vector<double>, dts, {}, "s", "dt of each Solve", .kind = FieldKind::kState);
  PLIANT_FIELD(std::vector<double>, seen, {}, "", "Values of `input` seen at each Solve",
               .kind = FieldKind::kState);
  PLIANT_FIELD(double, input, 0.0, "", "A value read at each Solve (link it to another field)");

  void Solve(const StepContext& c) override {
    value.set(3.9 * value() * (1 - value()));
    count.set(count() + 1);
    times.edit().push_back(c.time);
    dts.edit().push_back(c.dt);
    seen.edit().push_back(input());
    point_[0] = Eigen::Vector3d(value(), count(), c.time);
  }
  std::span<const Eigen::Vector3d> CurrentPositions() const override { return point_; }

 private:
  std::vector<Eigen::Vector3d> point_{Eigen::Vector3d::Zero()};
};

/// Goes invalid at a chosen step, as a diverging solver would.
class FailAt final : public Component, public Solver {
 public:
  PLIANT_FIELD(int, step, 3, "", "Step at which to fail", .min = 0.0);
  void Solve(const StepContext& c) override {
    if (c.step >= step()) SetInvalid("diverged (on purpose)");
  }
};

/// Every kind of field, with ranges, a required field and links.
class Everything final : public Component {
 public:
  PLIANT_FIELD(bool, flag, false, "", "A bool");
  PLIANT_FIELD(int, count, 2, "", "An int in [0, 10]", .min = 0.0, .max = 10.0);
  PLIANT_FIELD(double, ratio, 0.3, "", "Like a Poisson ratio, in (-1, 0.5)", .min = -1.0,
               .max = 0.5, .min_open = true, .max_open = true);
  PLIANT_FIELD(std::string, label, "none", "", "A string");
  PLIANT_FIELD(Shape, shape, Shape::box, "", "An enum");
  PLIANT_FIELD(Vec3, offset, Vec3(1, 2, 3), "m", "A Vec3");
  PLIANT_FIELD(std::vector<double>, weights, {}, "", "Numbers", .min = 0.0);
  PLIANT_FIELD(std::vector<int>, indices, {}, "", "Indices", .min = 0.0);
  PLIANT_FIELD(std::vector<Vec3>, points, {}, "m", "Points");
  PLIANT_FIELD(IndexTuples<4>, tetrahedra, {}, "", "Index tuples of 4");
  PLIANT_FIELD(double, needed, 0.0, "Pa", "A required value", .required = true);
  PLIANT_LINK(StateContainer, state, "A state container");
  PLIANT_LINK_LIST(Recorder, recorders, "Several recorders");
};

PLIANT_REGISTER_COMPONENT(Recorder, "Test", "Records its Solve calls");
PLIANT_REGISTER_COMPONENT(FailAt, "Test", "Goes invalid at a given step");
PLIANT_REGISTER_COMPONENT(Everything, "Test", "Has a field of every type");

inline void RegisterTestComponents() {
  static bool done = false;
  if (done) return;
  done = true;
  detail::RegisterLocal(ComponentRegistry::Global(), "test");
}

}  // namespace pliant::core::testing

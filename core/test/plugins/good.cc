// A minimal valid plugin with one component.
#include "pliant/core/plugin.h"

namespace {
class GoodThing final : public pliant::core::Component {
 public:
  PLIANT_FIELD(double, size, 1.0, "m", "How big", .min = 0.0);
};
PLIANT_REGISTER_COMPONENT(GoodThing, "Test", "A component from a test plugin");

// Goes invalid at a chosen step, as a diverging solver would (runner exit code 3).
class FailingSolver final : public pliant::core::Component, public pliant::core::Solver {
 public:
  PLIANT_FIELD(int, failAtStep, 3, "", "Step at which the solver reports divergence",
               .min = 0.0);
  void Solve(const pliant::core::StepContext& c) override {
    if (c.step >= failAtStep()) SetInvalid("Newton iterations diverged (test)");
  }
};
PLIANT_REGISTER_COMPONENT(FailingSolver, "Test", "A solver that fails on purpose");
}  // namespace

PLIANT_PLUGIN("testplugin_good", "2.3.4", "A test plugin");

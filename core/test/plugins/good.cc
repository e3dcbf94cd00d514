// A minimal valid plugin with one component.
#include "pliant/core/plugin.h"

namespace {
class GoodThing final : public pliant::core::Component {
 public:
  PLIANT_FIELD(double, size, 1.0, "m", "How big", .min = 0.0);
};
PLIANT_REGISTER_COMPONENT(GoodThing, "Test", "A component from a test plugin");
}  // namespace

PLIANT_PLUGIN("testplugin_good", "2.3.4", "A test plugin");

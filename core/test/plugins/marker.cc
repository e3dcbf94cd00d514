// A plugin whose loading shows: its library constructor, which dlopen runs before any entry
// point is looked up, writes the file named by PLIANT_TEST_PLUGIN_MARKER. Tests check that a
// refused plugin path never got that far.
#include <cstdio>
#include <cstdlib>

#include "pliant/core/plugin.h"

namespace {
__attribute__((constructor)) void WriteMarker() {
  const char* path = std::getenv("PLIANT_TEST_PLUGIN_MARKER");
  if (path == nullptr || *path == '\0') return;
  if (std::FILE* f = std::fopen(path, "w")) {
    std::fputs("the constructor of testplugin_marker ran\n", f);
    std::fclose(f);
  }
}

class MarkerThing final : public pliant::core::Component {
 public:
  PLIANT_FIELD(int, count, 0, "", "A number, so that the component has a field", .min = 0.0);
};
PLIANT_REGISTER_COMPONENT(MarkerThing, "Test", "A component from the marker test plugin");
}  // namespace

PLIANT_PLUGIN("testplugin_marker", "0.1.0", "A test plugin whose constructor writes a file");

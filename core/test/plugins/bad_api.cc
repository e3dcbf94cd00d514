// A plugin that claims another plugin API version: the host must refuse it.
#include "pliant/core/plugin.h"

extern "C" __attribute__((visibility("default"))) const PliantPluginInfo* pliant_plugin_info() {
  static const PliantPluginInfo info = {PLIANT_PLUGIN_API_VERSION + 41, "bad_api", "0.0.1",
                                        "built against a future API", nullptr};
  return &info;
}

// The render plugin's entry point: `<RequiredPlugin name="render"/>` loads this library and
// registers the components of components.cc.
#include "pliant/core/plugin.h"

PLIANT_PLUGIN("render", "0.1.0",
              "Off-screen rendering (OSMesa): cameras, visual models, PNG and depth snapshots");

// The contact module's plugin entry point (components register in their own .cc).
#include "pliant/core/plugin.h"

PLIANT_PLUGIN("contact", "0.1.0",
              "Collision detection (FCL) between rigid meshes or primitives and FEM bodies, "
              "penalty contact");

// The fem module's plugin entry point (one per module; components register in their own .cc).
#include "pliant/core/plugin.h"

PLIANT_PLUGIN("fem", "0.1.0",
              "Corotational tetrahedral FEM: meshes, force fields, masses, solvers, contact");

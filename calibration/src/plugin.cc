// The calibration module's plugin entry point (one per module; components register in their
// own .cc).
#include "pliant/core/plugin.h"

PLIANT_PLUGIN("calibration", "0.1.0",
              "Material calibration from RGB-D recordings: disc loads, a re-fittable static "
              "solver, eq. (4) of Ficuciello et al. minimised by Nelder-Mead");

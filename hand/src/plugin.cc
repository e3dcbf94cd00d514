// The hand plugin's one entry point (`<RequiredPlugin name="hand"/>`).
#include "pliant/core/plugin.h"

PLIANT_PLUGIN("hand", "0.1.0",
              "SCHUNK S5FH hand: URDF kinematics, mechanical synergies, CLIK, simulated driver");

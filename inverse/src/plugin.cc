#include "pliant/core/plugin.h"

PLIANT_PLUGIN("inverse", "0.1.0",
              "Inverse FEM control: fingertip forces as Lagrange multipliers, compliance in "
              "constraint space, QP on force and stroke limits, multi-rate loops");

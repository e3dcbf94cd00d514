// The two SOFA peer scenes of tests/reference/sofa (cantilever.scn, cylinder.scn), built
// with the same parameters, for the regression tests and the benchmarks. dt = 0.01,
// DiagonalMass massDensity 0.2, E = 1000, nu = 0.4, EulerImplicitSolver Rayleigh 0.1 / 0.1,
// one end fixed by a BoxROI. Units are SOFA's (consistent, unspecified).
#pragma once

#include <memory>

#include "pliant/fem/implicit_euler.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

struct SofaScene {
  TetMesh mesh;
  std::unique_ptr<SoftBody> body;
  ImplicitEulerOptions euler;
  int tracked_node = -1;  ///< the node whose final position SOFA's README gives
};

/// cantilever.scn: 8x26x8 grid on [-5,5]x[0,40]x[-5,5], gravity (0,0,-9), box y in [-1,0.1]
/// fixed, CG 25 iterations. Tracked node: rest (5, 40, 5).
SofaScene MakeSofaCantilever(FemMethod method = FemMethod::kLarge);
/// cylinder.scn: CylinderGrid 9x9x27, r = 5, length 40 along z, gravity (0,-9,0), box
/// z in [-1, 0.1] fixed, direct solver (here the factor-preconditioned CG). Tracked node: rest
/// (0, 5, 40).
SofaScene MakeSofaCylinder(FemMethod method = FemMethod::kLarge);

}  // namespace pliant::fem

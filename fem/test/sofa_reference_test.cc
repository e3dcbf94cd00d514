// The SOFA peer scenes (tests/reference/sofa) run to their end and compared with SOFA's
// recorded final states. The grids and the 6-tet cut reproduce SOFA's node for node, and the
// force, mass and time integration follow SOFA's definitions, so the states agree up to
// floating-point summation order, amplified over the run (cantilever: 1000 steps of a CG
// truncated at 25 iterations). Tolerances: 1e-3 absolute on positions (displacements ~ 20-30,
// so ~ 5e-5 relative), 1e-4 relative on the displacement statistics. A different cut (or
// QR vs polar rotations) moves the tip by ~1e-2 to 1e-1: those would fail.
#include <gtest/gtest.h>

#include "pliant/fem/sofa_scenes.h"

namespace pliant::fem {
namespace {

struct Stats {
  double max_u = 0, mean_u = 0;
};

Stats DisplacementStats(const SoftBody& body, const SoftBodyState& s) {
  Stats st;
  for (int i = 0; i < body.num_nodes(); ++i) {
    const double u = (s.x - body.fem().rest_positions()).segment<3>(3 * i).norm();
    st.max_u = std::max(st.max_u, u);
    st.mean_u += u / body.num_nodes();
  }
  return st;
}

TEST(SofaReference, CantileverLargeAfter1000Steps) {
  SofaScene scene = MakeSofaCantilever(FemMethod::kLarge);
  ASSERT_EQ(scene.body->fixed_dofs().size(), 3u * 64);  // the y = 0 face, 8 x 8 nodes
  ImplicitEulerSolver solver(*scene.body, scene.euler);
  SoftBodyState state = scene.body->RestState();
  for (int step = 0; step < 1000; ++step) solver.Step(state);
  EXPECT_NEAR(state.time, 10.0, 1e-9);
  const Vec3 tip = state.x.segment<3>(3 * scene.tracked_node);
  EXPECT_NEAR(tip.x(), 4.59849967, 1e-3);
  EXPECT_NEAR(tip.y(), 34.5572031, 1e-3);
  EXPECT_NEAR(tip.z(), -22.6027094, 1e-3);
  const Stats st = DisplacementStats(*scene.body, state);
  EXPECT_NEAR(st.max_u, 28.1370718, 1e-4 * 28.1370718);
  EXPECT_NEAR(st.mean_u, 12.5093502, 1e-4 * 12.5093502);
}

TEST(SofaReference, CylinderLargeAfter200Steps) {
  SofaScene scene = MakeSofaCylinder(FemMethod::kLarge);
  ImplicitEulerSolver solver(*scene.body, scene.euler);
  SoftBodyState state = scene.body->RestState();
  for (int step = 0; step < 200; ++step) {
    const StepReport r = solver.Step(state);
    ASSERT_TRUE(r.linear_converged) << "step " << step;
  }
  const Vec3 tip = state.x.segment<3>(3 * scene.tracked_node);
  EXPECT_NEAR(tip.x(), 0.00214829, 1e-3);
  EXPECT_NEAR(tip.y(), -17.0596473, 1e-3);
  EXPECT_NEAR(tip.z(), 38.3285298, 1e-3);
  const Stats st = DisplacementStats(*scene.body, state);
  EXPECT_NEAR(st.max_u, 22.1228808, 1e-4 * 22.1228808);
  EXPECT_NEAR(st.mean_u, 10.195835, 1e-4 * 10.195835);
  RecordProperty("refactorizations", solver.num_refactorizations());
}

}  // namespace
}  // namespace pliant::fem

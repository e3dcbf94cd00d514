// The threaded QP loop and the main thread: a stress test of the hand-over. The QP loop runs
// free (hundreds of thousands of ticks per second, each rewriting lambda, delta, the actuators'
// force and displacement and the effector's error) while the main thread reads them: a
// FieldMonitor outside the sub-loops at every step (as a Snapshot at the root would), and the
// test itself 20 times per step under MultiRateAnimationLoop::PauseFastLoop. One QP solve writes
// qp.lambda[i] and a_i.force (and qp.delta[i], a_i.displacement) from the same number: a read
// that overlapped a tick would see them differ (and would race on the status string). Every
// read must be consistent (without the pause, about 1 read in 600 was not).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "pliant/core/animation_loops.h"
#include "pliant/core/scene.h"
#include "pliant/inverse/components.h"

namespace pliant::inverse {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

std::string SceneXml(const std::string& monitor_file) {
  return R"(<?xml version="1.0"?>
<Node name="root" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  <MultiRateAnimationLoop subloops="object control" rates="50 600" threaded="true" pacing="free"/>
  <CylinderGridTopology name="grid" n="5 5 7" radius="0.02" length="0.06"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.05" method="svd"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-1 -1 -0.001 1 1 0.001"/>
    <FixedConstraint name="palm" indices="@base.indices"/>
    <InverseFemSolver name="fem" topology="@../grid" state="@dof" forceField="@elastic"
                      mass="@mass" constraints="@palm" actuators="@/control/a0 @/control/a1 @/control/a2"
                      effectors="@/control/top"/>
  </Node>
  <Node name="control">
    <TargetTrajectory name="trajectory" times="0 0.5 1" points="1"
                      waypoints="0 0 0.0596  -0.003 0.001 0.0596  0.002 -0.002 0.0596"/>
    <ForcePointActuator name="a0" index="114" maxForce="1" maxForceVariation="1e-4"/>
    <ForcePointActuator name="a1" index="130" maxForce="1" maxForceVariation="1e-4"/>
    <ForcePointActuator name="a2" index="90" maxForce="1" maxForceVariation="1e-4"/>
    <PositionEffector name="top" indices="162" target="@trajectory.position" weight="1 1 0"/>
    <QPInverseSolver name="qp" model="@/object/fem" epsilon="1e-6"/>
  </Node>
  <!-- Outside the sub-loops, so ticked by the main thread; after control, so initialised after
       the QP has sized lambda and delta. -->
  <Node name="watch">
    <FieldMonitor fields="/control/qp.solves /control/qp.lambda /control/qp.delta /control/a0.force /control/a1.force /control/a2.force /control/a0.displacement /control/a1.displacement /control/a2.displacement"
                  file=")" + monitor_file + R"("/>
  </Node>
</Node>
)";
}

std::vector<double> ParseRow(const std::string& line) {
  std::vector<double> v;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
  return v;
}

TEST(InverseThreaded, MainThreadReadersNeverSeeAHalfWrittenQpTick) {
  const std::string csv = ::testing::TempDir() + "inverse_threaded_monitor.csv";
  auto scene = core::Scene::LoadString(SceneXml(csv), "threaded.xml");
  scene->Init();
  auto* loop = scene->Find<core::MultiRateAnimationLoop>("MultiRateAnimationLoop");
  auto* qp = scene->Find<QPInverseSolver>("control/qp");
  std::vector<ForcePointActuator*> a;
  for (const char* name : {"control/a0", "control/a1", "control/a2"})
    a.push_back(scene->Find<ForcePointActuator>(name));
  const std::set<std::string> statuses = {"waiting", "optimal", "infeasible_relaxed",
                                          "max_iterations", "unbounded", "invalid_problem"};
  int mismatches = 0, checks = 0;
  for (int k = 0; k < 600; ++k) {  // 50 FEM updates, 1 s of scene time
    const core::StepStatus status = scene->Step();
    ASSERT_TRUE(status.ok) << (status.invalid.empty() ? std::string()
                                                      : status.invalid[0]->Describe());
    for (int r = 0; r < 20; ++r) {  // (without the pause, about 1 read in 600 was torn)
      const auto pause = loop->PauseFastLoop();
      const std::vector<double>& lambda = qp->lambda.value();
      const std::vector<double>& delta = qp->delta.value();
      for (int i = 0; i < 3; ++i) {
        mismatches += lambda[i] != a[i]->force.value();
        mismatches += delta[i] != a[i]->displacement.value();
      }
      mismatches += statuses.count(qp->status.value()) == 0;
      ++checks;
    }
  }
  scene->loop().Stop();
  const auto ticks = loop->tickCounts.value();
  scene->Cleanup();
  EXPECT_EQ(mismatches, 0) << "in " << checks << " reads between steps";

  // The root monitor's rows (written during the steps, the QP loop held meanwhile).
  std::ifstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));  // header
  int rows = 0, bad_rows = 0;
  double last_solves = -1;
  bool solves_decrease = false;
  while (std::getline(in, line)) {
    const std::vector<double> v = ParseRow(line);
    ASSERT_EQ(v.size(), 14u) << line;  // time, solves, lambda x3, delta x3, force x3, disp. x3
    bool ok = true;
    for (int i = 0; i < 3; ++i) ok = ok && v[2 + i] == v[8 + i] && v[5 + i] == v[11 + i];
    bad_rows += !ok;
    solves_decrease = solves_decrease || v[1] < last_solves;
    last_solves = v[1];
    ++rows;
  }
  EXPECT_EQ(rows, 600);
  EXPECT_EQ(bad_rows, 0) << "of " << rows << " monitor rows";
  EXPECT_FALSE(solves_decrease);
  // The QP loop did run freely alongside (many ticks per main-thread step), and solved.
  ASSERT_EQ(ticks.size(), 2u);
  EXPECT_GT(ticks[1], 600);
  EXPECT_GT(last_solves, 600);
}

}  // namespace
}  // namespace pliant::inverse

// InverseFemSolver with dynamics="implicitEuler": every FEM update is one step of
// fem::ImplicitEulerSolver under the QP's forces. Checked against that solver, run beside the
// scene on an identical SoftBody with the same forces as point loads: the states agree to
// round-off, and the step lands where the QP's linear prediction said (the step is linear in
// lambda). Also: the object tracks a target from XML, Reset replays, the bundled scene runs,
// bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include "pliant/core/error.h"
#include "pliant/core/scene.h"
#include "pliant/fem/implicit_euler.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/inverse/components.h"

namespace pliant::inverse {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

// The cylinder of components_test.cc (r 2 cm, h 6 cm, 5 x 5 x 7 nodes, base held), dynamic.
std::string SceneXml(const std::string& fem_attrs, const std::string& effector_attrs,
                     const std::string& loop = "<DefaultAnimationLoop/>",
                     const std::string& dt = "dt=\"0.02\"") {
  return R"(<?xml version="1.0"?>
<Node name="root" gravity="0 0 -9.81" )" + dt + R"(>
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  )" + loop + R"(
  <CylinderGridTopology name="grid" n="5 5 7" radius="0.02" length="0.06"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.3" method="svd"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-1 -1 -0.001 1 1 0.001"/>
    <FixedConstraint name="palm" indices="@base.indices"/>
    <InverseFemSolver name="fem" topology="@../grid" state="@dof" forceField="@elastic"
                      mass="@mass" constraints="@palm" actuators="@/control/a0 @/control/a1 @/control/a2"
                      effectors="@/control/top" )" + fem_attrs + R"(/>
  </Node>
  <Node name="control">
    <ForcePointActuator name="a0" index="114" maxForce="0.5"/>
    <ForcePointActuator name="a1" index="130" maxForce="0.5"/>
    <ForcePointActuator name="a2" index="90" maxForce="0.5"/>
    <PositionEffector name="top" indices="162" )" + effector_attrs + R"(/>
    <QPInverseSolver name="qp" model="@/object/fem" epsilon="1e-6"/>
  </Node>
</Node>
)";
}

std::string LoadError(const std::string& xml) {
  try {
    auto scene = core::Scene::LoadString(xml, "dynamic.xml");
    scene->Init();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

Eigen::VectorXd Flatten(const std::vector<Vec3>& p) {
  Eigen::VectorXd x(3 * p.size());
  for (size_t i = 0; i < p.size(); ++i) x.segment<3>(3 * i) = p[i];
  return x;
}

TEST(InverseDynamic, EachUpdateIsTheImplicitEulerStepUnderTheQpForces) {
  auto scene = core::Scene::LoadString(
      SceneXml("dynamics=\"implicitEuler\" rayleighStiffness=\"0.05\" rayleighMass=\"0.3\"",
               "target=\"-0.002 0.001 0.0596\" weight=\"1 1 0\""),
      "dynamic.xml");
  scene->Init();
  auto* fem = scene->Find<InverseFemSolver>("object/fem");
  auto* dof = scene->Find<fem::MechanicalObject>("object/dof");
  auto* qp = scene->Find<QPInverseSolver>("control/qp");
  ASSERT_NE(fem, nullptr);

  // The same body, built from the scene's components as SoftBodySolverComponent does, stepped
  // by fem::ImplicitEulerSolver (CHOLMOD) with the forces as point loads.
  const fem::TetMesh& mesh = fem->topology->mesh();
  fem::SoftBody body(mesh, fem->forceField->Parameters(), fem->mass->NodeMasses(mesh));
  body.SetFixedNodes(scene->Find<fem::FixedConstraint>("object/palm")->indices.value());
  body.SetGravity(fem->node()->context_gravity(), true);
  fem::ImplicitEulerOptions o;
  o.dt = 0.02;
  o.rayleigh_stiffness = 0.05;
  o.rayleigh_mass = 0.3;
  o.linear_solver = fem::LinearSolverKind::kCholmod;
  fem::ImplicitEulerSolver reference(body, o);

  double worst_state = 0, worst_prediction = 0, scale = 0;
  for (int k = 0; k < 40; ++k) {
    // What the FEM update of this step applies: the QP's newest forces and their prediction.
    InverseCommand command;
    std::uint64_t seen = 0;
    fem->command().FetchIfNewer(&command, &seen);
    fem::SoftBodyState s{Flatten(dof->position.value()), Flatten(dof->velocity.value()), 0.0};
    std::vector<fem::PointForce> loads;
    for (int i = 0; i < fem->actuator_rows().size(); ++i)
      fem->actuator_rows().rows[i].AppendForces(command.lambda[i], loads);
    body.SetPointForces(loads);
    const fem::StepReport r = reference.Step(s);
    ASSERT_TRUE(r.linear_converged);

    ASSERT_TRUE(scene->Step().ok) << "step " << k;
    EXPECT_EQ(fem->status.value(), "stepped");
    const Eigen::VectorXd x = Flatten(dof->position.value());
    const Eigen::VectorXd v = Flatten(dof->velocity.value());
    worst_state = std::max(worst_state, (x - s.x).lpNorm<Eigen::Infinity>());
    worst_state = std::max(worst_state, o.dt * (v - s.v).lpNorm<Eigen::Infinity>());
    scale = std::max(scale, (x - Flatten(mesh.points)).lpNorm<Eigen::Infinity>());
    if (command.prediction.size() > 0) {  // from step 1 on: the QP had a W
      const Eigen::VectorXd h_e = fem->effector_rows().Evaluate(s.x);
      worst_prediction =
          std::max(worst_prediction, (h_e - command.prediction).lpNorm<Eigen::Infinity>());
      EXPECT_LT(fem->linearizationError.value(), 1e-12) << "step " << k;
    }
  }
  std::printf("largest displacement %.3g m; component vs fem::ImplicitEulerSolver %.3g m; step "
              "vs prediction %.3g m\n", scale, worst_state, worst_prediction);
  EXPECT_GT(scale, 1e-3);  // the body moved (sags, bends): millimetres
  EXPECT_LT(worst_state, 1e-10 * scale) << "component vs fem::ImplicitEulerSolver";
  EXPECT_LT(worst_prediction, 1e-10 * scale) << "the step vs the QP's linear prediction";
  EXPECT_GT(qp->solves.value(), 0);
  EXPECT_EQ(fem->updates.value(), 40);
  // Damped, the top settles on the target (x and y controlled) within the 0.8 s.
  const Vec3 top = dof->position.value()[162];
  EXPECT_LT((top - Vec3(-0.002, 0.001, 0.0596)).head<2>().norm(), 1e-5);
}

TEST(InverseDynamic, TheTwoRateLoopTracksAndIsDeterministic) {
  const std::string loop = "<MultiRateAnimationLoop subloops=\"object control\" rates=\"50 600\"/>";
  const std::string xml = SceneXml("dynamics=\"implicitEuler\"",
                                   "target=\"0.0015 0 0.0596\" weight=\"1 1 0\"", loop, "");
  auto run = [&]() {
    auto scene = core::Scene::LoadString(xml, "dynamic.xml");
    scene->Init();
    for (int k = 0; k < 600; ++k) EXPECT_TRUE(scene->Step().ok);  // 1 s, 50 FEM steps
    EXPECT_EQ(scene->Find<InverseFemSolver>("object/fem")->updates.value(), 50);
    EXPECT_LT(scene->Find<InverseFemSolver>("object/fem")->linearizationError.value(), 1e-12);
    return scene->Find<fem::MechanicalObject>("object/dof")->position.value();
  };
  const auto a = run();
  EXPECT_EQ(a, run());  // bitwise
  EXPECT_LT((a[162] - Vec3(0.0015, 0, 0.0596)).head<2>().norm(), 2e-5);
}

TEST(InverseDynamic, ResetReplaysTheSameRun) {
  // Reset forgets the kept linearisation: the replay re-linearises the restored state.
  auto scene = core::Scene::LoadString(
      SceneXml("dynamics=\"implicitEuler\"", "target=\"-0.001 0.001 0.0596\" weight=\"1 1 0\""),
      "dynamic.xml");
  scene->Init();
  auto* dof = scene->Find<fem::MechanicalObject>("object/dof");
  auto run = [&]() {
    for (int k = 0; k < 15; ++k) EXPECT_TRUE(scene->Step().ok);
    return std::make_pair(dof->position.value(), dof->velocity.value());
  };
  const auto a = run();
  scene->Reset();
  EXPECT_EQ(scene->Find<InverseFemSolver>("object/fem")->updates.value(), 0);
  const auto b = run();
  EXPECT_EQ(a.first, b.first);  // bitwise
  EXPECT_EQ(a.second, b.second);
}

TEST(InverseDynamic, BadInputIsRefusedWithFileAndLine) {
  const std::string effector = "target=\"0 0 0.0596\"";
  // The InverseFemSolver element starts on line 13 of SceneXml; its last attribute line is 15.
  std::string m = LoadError(SceneXml("rayleighMass=\"0.2\"", effector));
  EXPECT_NE(m.find("dynamic.xml:13: error: InverseFemSolver '/object/fem': rayleighMass applies "
                   "to dynamics = implicitEuler only (dynamics is quasiStatic)"),
            std::string::npos)
      << m;
  m = LoadError(SceneXml("dynamics=\"explicitEuler\"", effector));
  EXPECT_NE(m.find("dynamic.xml:13: error:"), std::string::npos) << m;
  EXPECT_NE(m.find("explicitEuler"), std::string::npos) << m;
  EXPECT_NE(m.find("quasiStatic"), std::string::npos) << m;  // the choices are listed
  m = LoadError(SceneXml("dynamics=\"implicitEuler\" rayleighStiffness=\"-1\"", effector));
  EXPECT_NE(m.find("dynamic.xml:13: error:"), std::string::npos) << m;
  EXPECT_NE(m.find("rayleighStiffness"), std::string::npos) << m;
}

TEST(InverseDynamic, TheBundledSceneRunsAndTracks) {
  const std::string path = PLIANT_SOURCE_DIR "/scenes/inverse/dynamic_bend.xml";
  std::ifstream in(path);
  ASSERT_TRUE(in.good()) << path;
  std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto scene = core::Scene::LoadString(xml, path);
  scene->SetField("control/FieldMonitor.file", "/dev/null");
  scene->Init();
  auto* fem = scene->Find<InverseFemSolver>("object/fem");
  auto* rim = scene->Find<PositionEffector>("control/top");
  ASSERT_NE(fem, nullptr);
  ASSERT_NE(rim, nullptr);
  double worst_lin = 0;
  for (int k = 0; k < 1200; ++k) {  // 2 s at the control rate, 600 Hz
    ASSERT_TRUE(scene->Step().ok) << k;
    worst_lin = std::max(worst_lin, fem->linearizationError.value());
  }
  std::printf("scene: largest linearisation error %.3g m, final error %.3g m\n", worst_lin,
              rim->errorNorm.value());
  EXPECT_EQ(fem->status.value(), "stepped");
  EXPECT_LT(worst_lin, 1e-12);
  // At 2 s the target has held its end point for 0.5 s: the top is there to 0.1 mm.
  EXPECT_LT(rim->errorNorm.value(), 1e-4);
}

}  // namespace
}  // namespace pliant::inverse

// The mechanics components driven from XML: the SOFA cantilever scene reproduces the library
// path step for step; the static solver with the table; field errors carry the scene line.
#include "pliant/fem/mechanics_components.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "pliant/core/error.h"
#include "pliant/core/scene.h"
#include "pliant/fem/sofa_scenes.h"

namespace pliant::fem {
namespace {

// The path a user takes: the components come with the fem plugin.
const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

const char* kCantilever = R"(<?xml version="1.0"?>
<Node name="root" dt="0.01" gravity="0 0 -9">
  <RequiredPlugin name="fem"/>
  <RegularGridTopology name="grid" n="8 26 8" min="-5 0 -5" max="5 40 5"/>
  <Node name="beam">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="1000" poissonRatio="0.4" method="large"/>
    <DiagonalMass name="mass" massDensity="0.2"/>
    <BoxROI name="box" position="@../grid.position" box="-6 -1 -6 6 0.1 6"/>
    <FixedConstraint name="fixed" indices="@box.indices"/>
    <EulerImplicitSolver name="solver" topology="@../grid" state="@dof" forceField="@fem"
                         mass="@mass" constraints="@fixed" rayleighStiffness="0.1"
                         rayleighMass="0.1" iterations="25" tolerance="1e-9" threshold="1e-9"/>
  </Node>
</Node>
)";

TEST(MechanicsComponents, CantileverSceneMatchesTheLibrary) {
  auto scene = core::Scene::LoadString(kCantilever, "cantilever.xml");
  scene->Init();
  for (int i = 0; i < 50; ++i) scene->Step();
  auto* dof = scene->Find<MechanicalObject>("beam/dof");
  ASSERT_NE(dof, nullptr);
  EXPECT_EQ(scene->Find<BoxROI>("beam/box")->indices.value().size(), 64u);

  SofaScene ref = MakeSofaCantilever(FemMethod::kLarge);
  ImplicitEulerSolver solver(*ref.body, ref.euler);
  SoftBodyState state = ref.body->RestState();
  for (int i = 0; i < 50; ++i) solver.Step(state);
  double worst = 0;
  for (int i = 0; i < ref.body->num_nodes(); ++i)
    worst = std::max(worst, (dof->position.value()[i] - state.x.segment<3>(3 * i)).norm());
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT((state.x - ref.body->fem().rest_positions()).norm(), 1.0);  // it did move
  EXPECT_EQ(scene->Find<EulerImplicitSolver>("beam/solver")->linearIterations.value(), 25);
}

TEST(MechanicsComponents, StaticSolverOnTheTable) {
  // A cylinder (r 0.5, height 1) standing on the table, pressed by 50 N at its top centre
  // (node 2 + 5 (2 + 5 * 5) = 137) and by its weight; the top centre is held laterally and a
  // top rim node along x (frictionless table: no other lateral support).
  const char* xml = R"(<?xml version="1.0"?>
<Node name="root" dt="0.01" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <CylinderGridTopology name="grid" n="5 5 6" radius="0.5" length="1"/>
  <MechanicalObject name="dof"/>
  <TetrahedronFEMForceField name="elastic" youngModulus="1e4" poissonRatio="0.3" method="svd"/>
  <UniformMass name="mass" totalMass="2"/>
  <PartialFixedConstraint name="finger" indices="137" fixedDirections="1 1 0"/>
  <PartialFixedConstraint name="spin" indices="147" fixedDirections="1 0 0"/>
  <ConstantForceField name="push" indices="137" forces="0 0 -50"/>
  <PlaneContact name="table" normal="0 0 1" offset="0" stiffness="1e5"/>
  <StaticSolver name="newton" topology="@grid" state="@dof" forceField="@elastic" mass="@mass"
                partialConstraints="@finger @spin" forces="@push" contact="@table"/>
</Node>
)";
  auto scene = core::Scene::LoadString(xml, "table.xml");
  scene->Init();
  ASSERT_TRUE(scene->Find<MechanicalObject>("dof")->position.value()[137].isApprox(Vec3(0, 0, 1)));
  ASSERT_TRUE(
      scene->Find<MechanicalObject>("dof")->position.value()[147].isApprox(Vec3(0, 0.5, 1)));
  scene->Step();
  auto* newton = scene->Find<StaticSolver>("newton");
  EXPECT_EQ(newton->status.value(), "converged");
  EXPECT_NEAR(scene->Find<PlaneContact>("table")->contactForce.value().z(), 50 + 2 * 9.81,
              1e-6 * 70);
  EXPECT_GT(scene->Find<PlaneContact>("table")->contacts.value(), 0);
}

TEST(MechanicsComponents, BadFieldValuesNameTheLine) {
  std::string xml = kCantilever;
  xml.replace(xml.find("poissonRatio=\"0.4\""), 18, "poissonRatio=\"0.5\"");
  try {
    auto scene = core::Scene::LoadString(xml, "cantilever.xml");
    scene->Init();
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cantilever.xml:7:"), std::string::npos) << what;
    EXPECT_NE(what.find("poissonRatio"), std::string::npos) << what;
  }
  std::string bad_box = kCantilever;
  bad_box.replace(bad_box.find("box=\"-6 -1 -6 6 0.1 6\""), 22, "box=\"-6 -1 -6 6 0.1\"");
  try {
    auto scene = core::Scene::LoadString(bad_box, "cantilever.xml");
    scene->Init();
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("box has 5 values, expected 6"), std::string::npos)
        << e.what();
  }
}

TEST(MechanicsComponents, EveryFieldHasHelpAndUnits) {
  RegularGridTopology grid;
  CylinderGridTopology cylinder;
  MechanicalObject dof;
  TetrahedronFEMForceField fem;
  DiagonalMass diagonal;
  UniformMass uniform;
  BoxROI box;
  FixedConstraint fixed;
  PartialFixedConstraint partial;
  ConstantForceField forces;
  PlaneContact plane;
  EulerImplicitSolver euler;
  StaticSolver statics;
  for (const core::Component* c : std::initializer_list<const core::Component*>{
           &grid, &cylinder, &dof, &fem, &diagonal, &uniform, &box, &fixed, &partial, &forces,
           &plane, &euler, &statics}) {
    for (const core::BaseField* f : c->fields()) {
      EXPECT_FALSE(f->help().empty()) << c->class_name() << "." << f->name();
    }
  }
  EXPECT_EQ(fem.FindField("youngModulus")->units(), "Pa");
  EXPECT_EQ(euler.FindField("rayleighMass")->units(), "1/s");
  EXPECT_EQ(plane.FindField("stiffness")->units(), "N/m");
}

}  // namespace
}  // namespace pliant::fem

// Position-controlled fingertips from XML: touching fingertips close their gap on the nonlinear
// FEM, a retracted one carries no force, and a fingertip pulled back loses contact.
#include "pliant/inverse/contact_components.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "pliant/core/error.h"
#include "pliant/core/scene.h"

namespace pliant::inverse {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

// The cylinder of components_test.cc (r 2 cm, h 6 cm, base held): fingertips at (4, 2, 4) = 114
// on +x, (0, 1, 5) = 130 and (0, 3, 3) = 90 on the -x side.
std::string ContactXml(const std::string& c0, const std::string& c1, const std::string& c2) {
  return R"(<?xml version="1.0"?>
<Node name="root" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  <CylinderGridTopology name="grid" n="5 5 7" radius="0.02" length="0.06"/>
  <MechanicalObject name="dof"/>
  <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.05" method="svd"/>
  <DiagonalMass name="mass" massDensity="100"/>
  <BoxROI name="base" position="@grid.position" box="-1 -1 -0.001 1 1 0.001"/>
  <FixedConstraint name="palm" indices="@base.indices"/>
  <FingertipContact name="c0" index="114" )" + c0 + R"(/>
  <FingertipContact name="c1" index="130" )" + c1 + R"(/>
  <FingertipContact name="c2" index="90" )" + c2 + R"(/>
  <LagrangianContactSolver name="contact" topology="@grid" state="@dof" forceField="@elastic"
                           mass="@mass" constraints="@palm" contacts="@c0 @c1 @c2"/>
</Node>
)";
}

TEST(ContactComponents, TouchingFingertipsCloseTheirGapsAndARetractedOneIsFree) {
  auto scene = core::Scene::LoadString(
      ContactXml("stroke=\"0.002\"", "stroke=\"0.001\"", "stroke=\"-0.002\""), "contact.xml");
  scene->Init();
  ASSERT_TRUE(scene->Step().ok);
  auto* solver = scene->Find<LagrangianContactSolver>("contact");
  auto* c0 = scene->Find<FingertipContact>("c0");
  auto* c1 = scene->Find<FingertipContact>("c1");
  auto* c2 = scene->Find<FingertipContact>("c2");
  EXPECT_EQ(solver->status.value(), "converged") << solver->iterations.value();
  EXPECT_LE(solver->residual.value(), 1e-9);
  // Complementarity on the nonlinear FEM: pushing fingertips touch, the retracted one does not.
  EXPECT_GT(c0->force.value(), 0.0);
  EXPECT_GT(c1->force.value(), 0.0);
  EXPECT_NEAR(c0->gap.value(), 0.0, 1e-9);
  EXPECT_NEAR(c1->gap.value(), 0.0, 1e-9);
  EXPECT_EQ(c2->force.value(), 0.0);
  EXPECT_GT(c2->gap.value(), 1e-4);
  EXPECT_EQ(solver->activeContacts.value(), 2);
  // The contact point did follow the fingertip: 2 mm in along -x for c0.
  const Vec3 p0 = scene->Find<fem::MechanicalObject>("dof")->position.value()[114];
  EXPECT_NEAR(p0.x(), 0.02 - 0.002, 1e-9);

  // Pull c1 back 1 mm: c0 still pushes the object onto it (the -x side moves by more), so it
  // keeps touching, with less force.
  const double f1_before = c1->force.value();
  scene->SetField("c1.stroke", "-0.001");
  ASSERT_TRUE(scene->Step().ok);
  EXPECT_EQ(solver->status.value(), "converged");
  EXPECT_GT(c1->force.value(), 0.0);
  EXPECT_LT(c1->force.value(), f1_before);
  EXPECT_NEAR(c1->gap.value(), 0.0, 1e-9);
  // Pull c1 back 5 mm (beyond where c0 pushes the object): it loses contact; c0 alone pushes.
  const double f0_before = c0->force.value();
  scene->SetField("c1.stroke", "-0.005");
  ASSERT_TRUE(scene->Step().ok);
  EXPECT_EQ(solver->status.value(), "converged");
  EXPECT_EQ(c1->force.value(), 0.0);
  EXPECT_GT(c1->gap.value(), 0.0);
  EXPECT_NEAR(c0->gap.value(), 0.0, 1e-9);
  EXPECT_GT(c0->force.value(), 0.0);
  EXPECT_NE(c0->force.value(), f0_before);
  EXPECT_EQ(solver->activeContacts.value(), 1);
}

TEST(ContactComponents, EveryFieldHasHelp) {
  FingertipContact c;
  LagrangianContactSolver s;
  for (const core::Component* comp : std::initializer_list<const core::Component*>{&c, &s})
    for (const core::BaseField* f : comp->fields()) EXPECT_FALSE(f->help().empty()) << f->name();
}

TEST(ContactComponents, BadInputIsRefusedWithFileAndLine) {
  auto error = [](const std::string& xml) {
    try {
      auto scene = core::Scene::LoadString(xml, "contact.xml");
      scene->Init();
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string m = error(ContactXml("direction=\"0 0 0\"", "", ""));
  EXPECT_NE(m.find("contact.xml:11: error: FingertipContact '/c0': direction is zero"),
            std::string::npos)
      << m;
  std::string xml = ContactXml("", "", "");
  xml.replace(xml.find("index=\"90\""), 10, "index=\"500\"");
  m = error(xml);
  EXPECT_NE(m.find("contact.xml:13: error: FingertipContact '/c2': index 500 out of range [0, 175)"),
            std::string::npos)
      << m;
}

}  // namespace
}  // namespace pliant::inverse

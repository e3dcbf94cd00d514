// The inverse problem with unilateral contacts detected by the contact plugin: the QP chooses
// fingertip forces while the object is held by a table (or stopped by a wall) that can only
// push. Checked against physics and an independent forward solver:
//  - a free cylinder on a frictionless table, pressed on its top so that its side bulges to a
//    target (scenes/contact/inverse_table.xml): the bulge reaches the target; at rest the table
//    carries exactly the weight plus the press (equilibrium of the whole body); no
//    interpenetration, no pulling;
//  - the same cylinder under the QP's final force as a constant load, simulated forward by
//    ContactEulerSolver (projected Gauss-Seidel, not the QP): the same rest state;
//  - quasi-static: a held block pushed towards a wall, its corner asked through it, stops on
//    the wall, with the wall's rows entering the contact set as the corner arrives;
//  - Reset replays; friction and a link of the wrong type are refused with the field's line.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "contact_test_util.h"
#include "pliant/contact/lagrangian.h"
#include "pliant/core/error.h"
#include "pliant/core/scene.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/inverse/components.h"

namespace pliant::contact {
namespace {

using testing::Replace;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The bundled scene without its monitor (the tests write no CSV) and without rendering.
std::string TableScene() {
  std::string xml = ReadFile(PLIANT_SOURCE_DIR "/scenes/contact/inverse_table.xml");
  const std::size_t a = xml.find("<FieldMonitor");
  const std::size_t b = xml.find("/>", a);
  xml.erase(a, b + 2 - a);
  xml = Replace(xml, "<RequiredPlugin name=\"render\"/>", "");
  const std::size_t c = xml.find("<Camera");
  xml.erase(c, xml.find("/>", c) + 2 - c);
  for (const char* visual : {"<VisualSurface", "<VisualMarkers"}) {
    const std::size_t d = xml.find(visual);
    xml.erase(d, xml.find("/>", d) + 2 - d);
  }
  return xml;
}

constexpr double kTarget = 0.0208;  // m, the bulge's target x in the scene

double TotalMass(core::Scene& scene) {
  auto* mass = scene.Find<fem::DiagonalMass>("object/mass");
  auto* grid = scene.Find<fem::VolumeMeshComponent>("grid");
  return mass->NodeMasses(grid->mesh()).sum();
}

TEST(InverseContact, TheTableCarriesTheWeightAndThePressAndTheBulgeReachesItsTarget) {
  auto scene = core::Scene::LoadString(TableScene(), "inverse_table.xml");
  scene->Init();
  auto* press = scene->Find<inverse::ForcePointActuator>("control/press");
  auto* bulge = scene->Find<inverse::PositionEffector>("control/bulge");
  auto* qp = scene->Find<inverse::QPInverseSolver>("control/qp");
  auto* support = scene->Find<LagrangianContactResponse>("object/support");
  auto* fem = scene->Find<inverse::InverseFemSolver>("object/fem");
  ASSERT_NE(press, nullptr);
  double worst_penetration = 0;
  for (int i = 0; i < 150; ++i) {
    scene->Step();
    ASSERT_EQ(fem->status.value(), "stepped") << "step " << i;
    worst_penetration = std::max(worst_penetration, support->penetration.value());
    for (const Vec3& f : support->contactForces.value()) EXPECT_GE(f.z(), 0.0);
  }
  EXPECT_EQ(qp->status.value(), "optimal");
  EXPECT_LT(qp->complementarity.value(), 1e-12);
  // The bulge at its target (the remaining error is the energy term epsilon's).
  EXPECT_NEAR(bulge->position.value()[0].x(), kTarget, 1e-6);
  // The whole body at rest: the table's force balances the weight and the press.
  const double weight = TotalMass(*scene) * 9.81;
  const double press_force = press->force.value();
  EXPECT_GT(press_force, 0.3);  // it needs a real press (not the weight alone)
  EXPECT_NEAR(support->contactForce.value().z(), weight + press_force,
              1e-4 * (weight + press_force));
  EXPECT_NEAR(support->contactForce.value().x(), 0, 1e-9);
  EXPECT_NEAR(support->contactForce.value().y(), 0, 1e-9);
  // Held at the table's surface to the linearisation of the flat box (exact): no sinking.
  EXPECT_LT(worst_penetration, 1e-9);
  EXPECT_EQ(support->contacts.value(), 25);  // the whole base
  std::printf("press %.6f N, weight %.6f N, table %.6f N, bulge %.7f m\n", press_force, weight,
              support->contactForce.value().z(), bulge->position.value()[0].x());
}

TEST(InverseContact, TheForwardContactSolverUnderTheChosenForceComesToTheSameRest) {
  auto inverse_scene = core::Scene::LoadString(TableScene(), "inverse_table.xml");
  inverse_scene->Init();
  for (int i = 0; i < 150; ++i) inverse_scene->Step();
  const double lambda =
      inverse_scene->Find<inverse::ForcePointActuator>("control/press")->force.value();
  const Vec3 bulge_inverse =
      inverse_scene->Find<inverse::PositionEffector>("control/bulge")->position.value()[0];
  const Vec3 table_inverse =
      inverse_scene->Find<LagrangianContactResponse>("object/support")->contactForce.value();
  // The same object and table, the press a constant load from rest, ContactEulerSolver. Its
  // steps are shorter (2 ms): the free motion of a 20 ms step under the press alone would fall
  // 4 cm, through the table, before the contacts are found.
  std::string xml = Replace(TableScene(), "dt=\"0.02\"", "dt=\"0.002\"");
  const std::size_t a = xml.find("<InverseFemSolver");
  xml.erase(a, xml.find("/>", a) + 2 - a);
  const std::size_t b = xml.find("<Node name=\"control\">");
  xml.erase(b, xml.find("</Node>", b) + 7 - b);
  const std::string load = "<ConstantForceField name=\"press\" indices=\"162\" forces=\"0 0 " +
                           std::to_string(-lambda) + "\"/>\n" +
                           "<ContactEulerSolver name=\"euler\" topology=\"@../grid\" "
                           "state=\"@dof\" forceField=\"@elastic\" mass=\"@mass\" "
                           "responses=\"@support\" forces=\"@press\"/>\n";
  xml.insert(xml.find("</Node>"), load);
  auto forward = core::Scene::LoadString(xml, "forward_table.xml");
  forward->Init();
  for (int i = 0; i < 1500; ++i) forward->Step();
  auto* dof = forward->Find<fem::MechanicalObject>("object/dof");
  const Vec3 bulge_forward = dof->position.value()[89];
  const Vec3 table_forward =
      forward->Find<LagrangianContactResponse>("object/support")->contactForce.value();
  // std::to_string keeps 6 decimals of lambda (1e-6 N of ~0.7 N): the states agree to that.
  EXPECT_NEAR(bulge_forward.x(), bulge_inverse.x(), 2e-8);
  EXPECT_NEAR(bulge_forward.z(), bulge_inverse.z(), 2e-7);
  EXPECT_NEAR(table_forward.z(), table_inverse.z(), 1e-5);
}

TEST(InverseContact, APullThatLiftsOneSideOfTheBaseReleasesThoseRowsAndBalancesTheMoment) {
  // A fingertip glued to the top's +x edge (node 164) pulls up so that the base's +x edge
  // (node 14) rises 2 mm: the rows under that side must leave the contact set (the descent
  // from the contact set under the free forces finds it) and the cylinder tilts on its -x edge.
  std::string xml = Replace(TableScene(),
                            "<ForcePointActuator name=\"press\" index=\"162\" "
                            "direction=\"0 0 -1\" maxForce=\"3\"/>",
                            "<ForcePointActuator name=\"press\" index=\"164\" "
                            "direction=\"0 0 1\" maxForce=\"1\"/>");
  xml = Replace(xml, "indices=\"89\" target=\"0.0208 0 0.03\" weight=\"1 0 0\"",
                "indices=\"14\" target=\"0.02 0 0.002\" weight=\"0 0 1\"");
  auto scene = core::Scene::LoadString(xml, "lift.xml");
  scene->Init();
  auto* pull = scene->Find<inverse::ForcePointActuator>("control/press");
  auto* edge = scene->Find<inverse::PositionEffector>("control/bulge");
  auto* qp = scene->Find<inverse::QPInverseSolver>("control/qp");
  auto* support = scene->Find<LagrangianContactResponse>("object/support");
  auto* dof = scene->Find<fem::MechanicalObject>("object/dof");
  for (int i = 0; i < 150; ++i) scene->Step();
  EXPECT_EQ(qp->status.value(), "optimal");
  EXPECT_NEAR(edge->position.value()[0].z(), 0.002, 1e-7);
  EXPECT_LT(qp->touchingContacts.value(), 25);
  EXPECT_LT(support->penetration.value(), 1e-9);
  const auto& points = support->contactPoints.value();
  const auto& forces = support->contactForces.value();
  ASSERT_FALSE(points.empty());
  for (const Vec3& p : points) EXPECT_LT(p.x(), -0.01) << "a pushing row off the -x edge";
  // At rest, all forces vertical: the table carries the weight less the pull, and the moments
  // about the table's centre of pressure balance: F (x_F - x_c) = W (x_com - x_c).
  const double weight = TotalMass(*scene) * 9.81, f = pull->force.value();
  double table = 0, moment = 0;
  for (std::size_t i = 0; i < forces.size(); ++i) {
    table += forces[i].z();
    moment += forces[i].z() * points[i].x();
  }
  const double x_c = moment / table;
  EXPECT_NEAR(table, weight - f, 1e-6 * weight);
  auto* mass = scene->Find<fem::DiagonalMass>("object/mass");
  const Eigen::VectorXd m = mass->NodeMasses(scene->Find<fem::VolumeMeshComponent>("grid")->mesh());
  double x_com = 0;
  for (int i = 0; i < m.size(); ++i) x_com += m[i] * dof->position.value()[i].x();
  x_com /= m.sum();
  const double x_f = dof->position.value()[164].x();
  EXPECT_NEAR(f * (x_f - x_c), weight * (x_com - x_c), 1e-6 * weight * 0.02);
  std::printf("pull %.5f N (W/2 = %.5f N), %d rows push, centre of pressure x %.5f m\n", f,
              weight / 2, support->contacts.value(), x_c);
}

// A held block (base glued) whose corner is asked 2 mm through a wall 0.5 mm from its face;
// a fingertip pushes the opposite face. Quasi-static.
const char* kWall = R"(<?xml version="1.0"?>
<Node name="root" dt="1" gravity="0 0 0">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  <RequiredPlugin name="contact"/>
  <RegularGridTopology name="grid" n="4 4 7" min="0 0 0" max="0.04 0.04 0.1"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.3" method="svd"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-1 -1 -0.001 1 1 0.001"/>
    <FixedConstraint name="glued" indices="@base.indices"/>
    <BoxModel name="wall" halfExtents="0.01 0.1 0.1" translation="0.0505 0.02 0.1"/>
    <LagrangianContactResponse name="stop" topology="@../grid" models="@wall" FRICTION/>
    <InverseFemSolver name="fem" topology="@../grid" state="@dof" forceField="@elastic"
                      mass="@mass" constraints="@glued" actuators="@/control/push"
                      effectors="@/control/corner" contacts="CONTACTS"/>
  </Node>
  <Node name="control">
    <ForcePointActuator name="push" index="100" direction="1 0 0" maxForce="2"/>
    <PositionEffector name="corner" indices="111" target="0.042 0.04 0.1" weight="1 0 0"/>
    <QPInverseSolver name="qp" model="@/object/fem" epsilon="1e-9"/>
  </Node>
</Node>
)";

std::string WallScene(const std::string& friction = "", const std::string& contacts = "@stop") {
  return Replace(Replace(kWall, "FRICTION", friction), "CONTACTS", contacts);
}

TEST(InverseContact, QuasiStaticTheWallStopsACornerAskedThroughIt) {
  auto scene = core::Scene::LoadString(WallScene(), "wall.xml");
  scene->Init();
  auto* corner = scene->Find<inverse::PositionEffector>("control/corner");
  auto* qp = scene->Find<inverse::QPInverseSolver>("control/qp");
  auto* stop = scene->Find<LagrangianContactResponse>("object/stop");
  auto* fem = scene->Find<inverse::InverseFemSolver>("object/fem");
  int most_rounds = 0;
  for (int i = 0; i < 12; ++i) {
    scene->Step();
    ASSERT_EQ(fem->status.value(), "converged") << "step " << i;
    most_rounds = std::max(most_rounds, qp->contactRounds.value());
  }
  EXPECT_EQ(qp->status.value(), "optimal");
  // The wall's face is x = 0.0405: the corner (node 111, at x = 0.04 at rest) stops there.
  EXPECT_NEAR(corner->position.value()[0].x(), 0.0405, 2e-7);
  EXPECT_GT(stop->contacts.value(), 0);
  EXPECT_LT(stop->penetration.value(), 2e-7);
  EXPECT_GT(most_rounds, 1);  // rows changed state on the way
}

TEST(InverseContact, ResetReplaysTheSameRun) {
  auto scene = core::Scene::LoadString(TableScene(), "inverse_table.xml");
  scene->Init();
  auto* dof = scene->Find<fem::MechanicalObject>("object/dof");
  for (int i = 0; i < 20; ++i) scene->Step();
  const std::vector<Vec3> first = dof->position.value();
  scene->Reset();
  for (int i = 0; i < 20; ++i) scene->Step();
  const std::vector<Vec3>& second = dof->position.value();
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(first[i], second[i]) << "node " << i;
}

std::string LoadError(const std::string& xml) {
  try {
    auto scene = core::Scene::LoadString(xml, "wall.xml");
    scene->Init();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(InverseContact, FrictionAndAWrongLinkAreRefusedWithTheLine) {
  const std::string friction = LoadError(WallScene("friction=\"0.5\""));
  EXPECT_NE(friction.find("wall.xml:15"), std::string::npos) << friction;
  EXPECT_NE(friction.find("frictionless"), std::string::npos) << friction;
  const std::string wrong = LoadError(WallScene("", "@wall"));
  EXPECT_NE(wrong.find("wall.xml:15"), std::string::npos) << wrong;
  EXPECT_NE(wrong.find("UnilateralContactSource"), std::string::npos) << wrong;
}

}  // namespace
}  // namespace pliant::contact

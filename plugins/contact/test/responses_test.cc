// The contact responses in the quasi-static solvers: a rigid sphere indenting an elastic block
// against Hertz's solution, the contact force balanced by the load, and the penalty converging
// to the Lagrange-multiplier solution as its stiffness grows.
#include "pliant/contact/components.h"
#include "pliant/contact/lagrangian.h"

#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>
#include <cstdlib>
#include <string>

#include "pliant/core/error.h"
#include "pliant/core/scene.h"
#include "contact_test_util.h"

namespace pliant::contact {
namespace {


using testing::Replace;

// A quarter of a 60 x 60 x 30 mm block (symmetry planes x = 0 and y = 0, the base fixed), its
// top at z = 0, refined under the sphere; the sphere (R = 10 mm) starts touching the top at the
// origin and moves down `step` per quasi-static step.
const char* kIndentation = R"(<?xml version="1.0"?>
<Node name="root" dt="1" gravity="0 0 0">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <BoxMesh name="mesh" min="0 0 -0.03" max="0.03 0.03 0" elementSize="0.004"
           refinePoint="0 0 0" refineSize="SIZE" refineRadius="0.0025" growth="0.25"/>
  <Node name="block">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="10000" poissonRatio="0.3" method="polar"/>
    <UniformMass name="mass" totalMass="0.1"/>
    <BoxROI name="xsym" position="@../mesh.position" box="-1e-6 -1 -1 1e-6 1 1"/>
    <BoxROI name="ysym" position="@../mesh.position" box="-1 -1e-6 -1 1 1e-6 1"/>
    <BoxROI name="base" position="@../mesh.position" box="-1 -1 -0.030001 1 1 -0.029999"/>
    <PartialFixedConstraint name="x0" indices="@xsym.indices" fixedDirections="1 0 0"/>
    <PartialFixedConstraint name="y0" indices="@ysym.indices" fixedDirections="0 1 0"/>
    <FixedConstraint name="fixed" indices="@base.indices"/>
    <SphereModel name="ball" radius="0.01" translation="0 0 0.01" velocity="0 0 -STEP"/>
    <PenaltyContactResponse name="contact" topology="@../mesh" models="@ball"
                            areaStiffness="1e9"/>
    <StaticSolver name="newton" topology="@../mesh" state="@dof" forceField="@fem" mass="@mass"
                  constraints="@fixed" partialConstraints="@x0 @y0" interactions="@contact"
                  maxIterations="60"/>
  </Node>
</Node>
)";

struct Indentation {
  std::vector<double> depth, force, hertz;
};

// Runs the indentation on a mesh refined to `size` (m) under the sphere.
Indentation Indent(const std::string& size) {
  const double step = 1e-4;
  const std::string xml = Replace(Replace(kIndentation, "SIZE", size), "STEP", "0.0001");
  auto scene = core::Scene::LoadString(xml, "indentation.xml");
  scene->Init();
  auto* contact = scene->Find<PenaltyContactResponse>("block/contact");
  auto* ball = scene->Find<SphereModel>("block/ball");
  auto* newton = scene->Find<fem::StaticSolver>("block/newton");
  EXPECT_NE(contact, nullptr);
  if (contact == nullptr) return {};
  const double E = 1e4, nu = 0.3, R = 0.01;
  const double e_star = E / (1 - nu * nu);  // a rigid sphere on an elastic half-space
  Indentation out;
  for (int k = 1; k <= 3; ++k) {
    scene->Step();
    EXPECT_EQ(newton->status.value(), "converged") << "step " << k;
    const double delta = k * step;
    const double hertz = 4.0 / 3.0 * e_star * std::sqrt(R) * std::pow(delta, 1.5);
    // The block is pushed down; four quarters.
    const double simulated = -4 * contact->contactForce.value().z();
    out.depth.push_back(delta);
    out.force.push_back(simulated);
    out.hertz.push_back(hertz);
    // The reaction on the sphere is the opposite of the force on the block.
    EXPECT_LT((ball->force.value() + contact->contactForce.value()).norm(),
              1e-12 * contact->contactForce.value().norm());
    // Penalty: the surface is left a small fraction of the indentation inside the sphere.
    EXPECT_LT(contact->penetration.value(), 0.02 * delta);
    EXPECT_EQ(contact->droppedContacts.value(), 0);
    std::printf("edge %s m, indentation %.1f mm: force %.5f N, Hertz %.5f N (ratio %.3f), "
                "%d contacts\n", size.c_str(), 1e3 * delta, simulated, hertz, simulated / hertz,
                contact->contacts.value());
  }
  return out;
}

TEST(PenaltyContact, SphereIndentingABlockFollowsHertz) {
  const Indentation fine = Indent("0.00018");
  for (std::size_t k = 0; k < fine.depth.size(); ++k)
    EXPECT_NEAR(fine.force[k] / fine.hertz[k], 1.0, 0.10) << "indentation " << fine.depth[k];
  // The load grows as the 3/2 power of the indentation.
  const double exponent =
      std::log(fine.force[2] / fine.force[0]) / std::log(fine.depth[2] / fine.depth[0]);
  EXPECT_NEAR(exponent, 1.5, 0.1);
  // And the discretisation error shrinks with the mesh: a coarser mesh is further from Hertz.
  const Indentation coarse = Indent("0.0005");
  for (std::size_t k = 0; k < fine.depth.size(); ++k)
    EXPECT_GT(std::abs(coarse.force[k] / coarse.hertz[k] - 1),
              std::abs(fine.force[k] / fine.hertz[k] - 1)) << "indentation " << fine.depth[k];
}

// The block hangs from the sphere: its base pushed up by a dead load and nothing else holding
// it in z, so the contact must carry the load exactly (laterally, the symmetry planes hold the
// quarter's share of the sphere's outward push).
TEST(PenaltyContact, ContactForceBalancesTheLoad) {
  std::string xml = Replace(Replace(kIndentation, "SIZE", "0.0005"), "STEP", "0");
  xml = Replace(xml, R"(translation="0 0 0.01")", R"(translation="0 0 0.00995")");
  xml = Replace(xml, R"(<FixedConstraint name="fixed" indices="@base.indices"/>)",
                R"(<ConstantForceField name="lift" indices="@base.indices" forces="0 0 1e-5"/>)");
  xml = Replace(xml, R"(constraints="@fixed")", R"(forces="@lift")");
  auto scene = core::Scene::LoadString(xml, "hanging.xml");
  scene->Init();
  scene->Step();
  auto* newton = scene->Find<fem::StaticSolver>("block/newton");
  auto* contact = scene->Find<PenaltyContactResponse>("block/contact");
  const auto& base = scene->Find<fem::BoxROI>("block/base")->indices.value();
  ASSERT_EQ(newton->status.value(), "converged");
  const double load = 1e-5 * static_cast<double>(base.size());
  EXPECT_GT(contact->contacts.value(), 3);
  EXPECT_NEAR(contact->contactForce.value().z(), -load, 1e-6 * load);
}


struct Solution {
  double force = 0;        // N, on the full block (four quarters)
  double penetration = 0;  // m
  std::string status;
};

// The sphere 0.2 mm into the coarse block, by the penalty (areaStiffness > 0) or by Lagrange
// multipliers (areaStiffness = 0).
Solution Press(double area_stiffness) {
  std::string xml = Replace(Replace(kIndentation, "SIZE", "0.0005"), "STEP", "0.0002");
  if (area_stiffness == 0) {
    xml = Replace(xml, "PenaltyContactResponse", "LagrangianContactResponse");
    xml = Replace(xml, R"(areaStiffness="1e9")", "");
    xml = Replace(xml, "<StaticSolver", "<ContactStaticSolver");
    xml = Replace(xml, R"(interactions="@contact")", R"(responses="@contact")");
    xml = Replace(xml, R"(maxIterations="60")", "");
  } else {
    xml = Replace(xml, R"(areaStiffness="1e9")",
                  "areaStiffness=\"" + std::to_string(area_stiffness) + "\"");
  }
  auto scene = core::Scene::LoadString(xml, "press.xml");
  scene->Init();
  scene->Step();
  Solution out;
  if (area_stiffness == 0) {
    auto* c = scene->Find<LagrangianContactResponse>("block/contact");
    out.force = -4 * c->contactForce.value().z();
    out.penetration = c->penetration.value();
    out.status = scene->Find<ContactStaticSolver>("block/newton")->status.value();
  } else {
    auto* c = scene->Find<PenaltyContactResponse>("block/contact");
    out.force = -4 * c->contactForce.value().z();
    out.penetration = c->penetration.value();
    out.status = scene->Find<fem::StaticSolver>("block/newton")->status.value();
  }
  return out;
}

TEST(LagrangianContact, SphereIndentingABlockFollowsHertzWithoutInterpenetration) {
  const Solution lagrange = Press(0);
  ASSERT_EQ(lagrange.status, "converged");
  const double e_star = 1e4 / (1 - 0.09), delta = 2e-4;
  const double hertz = 4.0 / 3.0 * e_star * std::sqrt(0.01) * std::pow(delta, 1.5);
  EXPECT_NEAR(lagrange.force / hertz, 1.0, 0.12);
  EXPECT_LT(lagrange.penetration, 1e-7);  // the gap tolerance
  std::printf("Lagrange: force %.6f N (Hertz %.6f N), penetration %.2e m\n", lagrange.force,
              hertz, lagrange.penetration);
}

TEST(LagrangianContact, PenaltyConvergesToItAsTheStiffnessGrows) {
  const Solution lagrange = Press(0);
  ASSERT_EQ(lagrange.status, "converged");
  double last_error = 1e9, last_penetration = 1e9;
  for (double k : {1e7, 1e8, 1e9}) {
    const Solution penalty = Press(k);
    ASSERT_EQ(penalty.status, "converged") << "areaStiffness " << k;
    const double error = std::abs(penalty.force / lagrange.force - 1);
    std::printf("areaStiffness %.0e Pa/m: force %.6f N (Lagrange %.6f N, %.2e off), "
                "penetration %.2e m\n", k, penalty.force, lagrange.force, error,
                penalty.penetration);
    EXPECT_LT(error, last_error);
    EXPECT_LT(penalty.penetration, 0.5 * last_penetration);
    last_error = error;
    last_penetration = penalty.penetration;
  }
  EXPECT_LT(last_error, 0.01);
}


// Implicit Euler: a block dropped 1 mm onto a rigid plate (a BoxModel) comes to rest on it,
// the penalty carrying its weight, with nothing lost through the plate.
TEST(PenaltyContact, ABlockDroppedOnAPlateSettlesOnItInImplicitEuler) {
  const char* xml = R"(<?xml version="1.0"?>
<Node name="root" dt="0.005" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <RegularGridTopology name="grid" n="5 5 5" min="-0.01 -0.01 0.001" max="0.01 0.01 0.021"/>
  <Node name="block">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="20000" poissonRatio="0.3" method="polar"/>
    <DiagonalMass name="mass" massDensity="1000"/>
    <BoxModel name="plate" halfExtents="0.03 0.03 0.005" translation="0 0 -0.005"/>
    <PenaltyContactResponse name="contact" topology="@../grid" models="@plate"
                            areaStiffness="1e8"/>
    <EulerImplicitSolver name="euler" topology="@../grid" state="@dof" forceField="@fem"
                         mass="@mass" interactions="@contact" linearSolver="cholmod"
                         rayleighStiffness="0.05" rayleighMass="2"/>
  </Node>
</Node>
)";
  auto scene = core::Scene::LoadString(xml, "drop.xml");
  scene->Init();
  auto* contact = scene->Find<PenaltyContactResponse>("block/contact");
  auto* dof = scene->Find<fem::MechanicalObject>("block/dof");
  const double weight = 1000 * 0.02 * 0.02 * 0.02 * 9.81;
  double lowest = 1;
  for (int i = 0; i < 600; ++i) {  // 3 s
    scene->Step();
    ASSERT_TRUE(scene->Find<fem::EulerImplicitSolver>("block/euler")->valid()) << "step " << i;
    EXPECT_EQ(contact->droppedContacts.value(), 0) << "step " << i;
    double step_lowest = 1;
    for (const Vec3& p : dof->position.value()) step_lowest = std::min(step_lowest, p.z());
    lowest = std::min(lowest, step_lowest);
    // The outputs describe the state the step ended at (the plate's top is z = 0).
    EXPECT_NEAR(contact->penetration.value(), std::max(0.0, -step_lowest), 1e-15) << "step " << i;
  }
  // At rest: the bottom face (25 nodes) on the plate, the plate carrying the weight.
  EXPECT_EQ(contact->contacts.value(), 25);
  EXPECT_NEAR(contact->contactForce.value().z(), weight, 0.01 * weight);
  double speed = 0;
  for (const Vec3& v : dof->velocity.value()) speed = std::max(speed, v.norm());
  EXPECT_LT(speed, 1e-4);
  // The deepest any node went into the plate: the implicit step detects at its start, so at the
  // impact a node may travel one step (v dt, v = sqrt(2 g h)) before the penalty sees it, and
  // not further; the plate is 10 mm thick, so nothing tunnels.
  const double one_step = std::sqrt(2 * 9.81 * 0.001) * 0.005;
  EXPECT_GT(lowest, -one_step);
  EXPECT_LT(contact->penetration.value(), 2e-5);
}

// Implicit Euler with a moving shape: a plate pressing the top of a held cylinder at 20 mm/s
// (Rayleigh damping 0.1 s on the stiffness, as the solvers' default). The penalty's force
// approaches the Lagrangian solver's (ContactEulerSolver, the same steps) as its stiffness
// grows, first order in 1/k: the Rayleigh term does not act on the penalty, which would damp
// the absolute velocity of nodes the plate carries (a viscous force of a_k k v per node, far
// above the elastic one). The penalty's own damping acts on the velocity relative to the plate:
// once the top follows the plate it changes the force little, while it does slow an impact.
const char* kPressingPlate = R"(<?xml version="1.0"?>
<Node name="root" dt="0.01" gravity="0 0 0">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <CylinderGridTopology name="grid" n="5 5 7" radius="0.02" length="0.06"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="7489" poissonRatio="0.3" method="polar"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-0.1 -0.1 -0.001 0.1 0.1 0.001"/>
    <FixedConstraint name="palm" indices="@base.indices"/>
    <BoxModel name="plate" halfExtents="0.04 0.04 0.005" translation="0 0 0.0652"
              velocity="0 0 -0.02"/>
    RESPONSE
  </Node>
</Node>
)";

double PlateForce(const std::string& response, const std::string& solver, int steps,
                  double* penetration = nullptr) {
  const std::string xml = testing::Replace(kPressingPlate, "RESPONSE", response + "\n" + solver);
  auto scene = core::Scene::LoadString(xml, "plate.xml");
  scene->Init();
  for (int i = 0; i < steps; ++i) scene->Step();
  if (auto* p = scene->Find<PenaltyContactResponse>("object/contact")) {
    if (penetration != nullptr) *penetration = p->penetration.value();
    return -p->contactForce.value().z();
  }
  return -scene->Find<LagrangianContactResponse>("object/contact")->contactForce.value().z();
}

TEST(PenaltyContact, InImplicitEulerAMovingPlatesForceApproachesTheLagrangianOne) {
  const std::string euler =
      R"(<EulerImplicitSolver name="euler" topology="@../grid" state="@dof" forceField="@fem"
          mass="@mass" constraints="@palm" interactions="@contact" linearSolver="cholmod"
          rayleighStiffness="0.1" rayleighMass="0.1"/>)";
  const double lagrange = PlateForce(
      R"(<LagrangianContactResponse name="contact" topology="@../grid" models="@plate"
          proximity="0.0005"/>)",
      R"(<ContactEulerSolver name="euler" topology="@../grid" state="@dof" forceField="@fem"
          mass="@mass" constraints="@palm" responses="@contact" rayleighStiffness="0.1"
          rayleighMass="0.1"/>)", 30);
  ASSERT_GT(lagrange, 0.5);  // N: the plate 5.8 mm into a 6 cm cylinder
  double previous = 1e30;
  for (const char* k : {"1e7", "1e8", "1e9"}) {
    double penetration = 0;
    const double f = PlateForce(std::string(R"(<PenaltyContactResponse name="contact" topology="@../grid" models="@plate" areaStiffness=")") + k + "\"/>",
                                euler, 30, &penetration);
    const double rel = std::abs(f - lagrange) / lagrange;
    std::printf("areaStiffness %s: %.5f N against %.5f N (%.2e), penetration %.2e m\n", k, f,
                lagrange, rel, penetration);
    EXPECT_LT(rel, previous / 5) << k;  // first order in 1/k (a factor 10 per decade)
    previous = rel;
  }
  EXPECT_LT(previous, 0.002);
  // The penalty's damping, relative to the plate: the pressing force barely changes.
  const double damped = PlateForce(
      R"(<PenaltyContactResponse name="contact" topology="@../grid" models="@plate"
          areaStiffness="1e9" damping="0.001"/>)", euler, 30);
  const double undamped = PlateForce(
      R"(<PenaltyContactResponse name="contact" topology="@../grid" models="@plate"
          areaStiffness="1e9"/>)", euler, 30);
  EXPECT_NEAR(damped, undamped, 0.01 * undamped);
}

TEST(PenaltyContact, ItsDampingTakesEnergyFromAnImpact) {
  // A 20 mm cube falling 5 mm onto a plate, no Rayleigh damping, steps short against the
  // contact's period: the highest its lowest point rebounds after the first impact, without
  // the contact's damping and with it (beyond critical: c = 0.002 k against 2 sqrt(k m)).
  auto rebound = [](const std::string& damping) {
    const std::string xml = R"(<?xml version="1.0"?>
<Node name="root" dt="0.0001" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <RegularGridTopology name="grid" n="3 3 3" min="-0.01 -0.01 0.005" max="0.01 0.01 0.025"/>
  <Node name="block">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="1e6" poissonRatio="0.3" method="polar"/>
    <DiagonalMass name="mass" massDensity="1000"/>
    <BoxModel name="plate" halfExtents="0.03 0.03 0.005" translation="0 0 -0.005"/>
    <PenaltyContactResponse name="contact" topology="@../grid" models="@plate"
                            areaStiffness="1e7" maxPenetration="0.005" )" + damping + R"(/>
    <EulerImplicitSolver name="euler" topology="@../grid" state="@dof" forceField="@fem"
                         mass="@mass" interactions="@contact" linearSolver="cholmod"
                         rayleighStiffness="0" rayleighMass="0"/>
  </Node>
</Node>
)";
    auto scene = core::Scene::LoadString(xml, "bounce.xml");
    scene->Init();
    auto* dof = scene->Find<fem::MechanicalObject>("block/dof");
    bool touched = false, left = false;
    double highest = 0;
    for (int i = 0; i < 1000; ++i) {  // 0.1 s: the fall (32 ms), the impact, the rebound
      scene->Step();
      double lowest = 1;
      for (const Vec3& p : dof->position.value()) lowest = std::min(lowest, p.z());
      if (lowest <= 0) touched = true;
      if (touched && lowest > 0) left = true;
      if (left) highest = std::max(highest, lowest);
    }
    return highest;
  };
  const double free = rebound(""), damped = rebound("damping=\"0.002\"");
  std::printf("rebound: %.3e m undamped, %.3e m with damping\n", free, damped);
  EXPECT_GT(free, 1e-3);  // the implicit step loses some, the elastic impact most not
  EXPECT_LT(damped, 0.5 * free);
}

}  // namespace
}  // namespace pliant::contact

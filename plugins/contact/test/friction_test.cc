// Lagrangian contacts with Coulomb friction. Implicit Euler: an elastic block on an inclined
// support sticks below the friction angle atan(mu), and above it slides with the acceleration
// of a rigid block, g (sin theta - mu cos theta); without friction it slides at g sin theta.
// The incline is the gravity turned by theta about y over a level support.
#include "pliant/contact/lagrangian.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>

#include "pliant/core/error.h"
#include "pliant/core/scene.h"
#include "pliant/fem/mechanics_components.h"
#include "contact_test_util.h"

namespace pliant::contact {
namespace {


using testing::Replace;

// A 20 mm cube of 8 g resting on a support whose top is z = 0.
const char* kIncline = R"(<?xml version="1.0"?>
<Node name="root" dt="0.005" gravity="GRAVITY">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <RegularGridTopology name="grid" n="4 4 4" min="-0.01 -0.01 0" max="0.01 0.01 0.02"/>
  <Node name="block">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="1e5" poissonRatio="0.3" method="polar"/>
    <UniformMass name="mass" totalMass="0.008"/>
    <BoxModel name="support" halfExtents="0.3 0.3 0.01" translation="0 0 -0.01"/>
    <LagrangianContactResponse name="contact" topology="@../grid" models="@support"
                               friction="MU"/>
    <ContactEulerSolver name="euler" topology="@../grid" state="@dof" forceField="@fem"
                        mass="@mass" responses="@contact" rayleighStiffness="0.02"
                        rayleighMass="0"/>
  </Node>
</Node>
)";

constexpr double kG = 9.81, kMass = 0.008;

struct Slide {
  double x1 = 0, v1 = 0, x2 = 0, v2 = 0;  // centroid position and velocity along the slope
  Vec3 contact_force = Vec3::Zero();
  int sliding = 0, active = 0;
  double penetration = 0;
};

// Runs the block on a slope of `degrees` with friction `mu`; samples at 0.2 s and 0.4 s.
Slide RunOnSlope(double degrees, double mu) {
  const double theta = degrees * M_PI / 180;
  const std::string gravity = std::to_string(kG * std::sin(theta)) + " 0 " +
                              std::to_string(-kG * std::cos(theta));
  auto scene = core::Scene::LoadString(
      Replace(Replace(kIncline, "GRAVITY", gravity), "MU", std::to_string(mu)), "incline.xml");
  scene->Init();
  auto* dof = scene->Find<fem::MechanicalObject>("block/dof");
  auto* euler = scene->Find<ContactEulerSolver>("block/euler");
  auto* contact = scene->Find<LagrangianContactResponse>("block/contact");
  EXPECT_NE(euler, nullptr);
  if (euler == nullptr) return {};
  auto mean = [&](const std::vector<Vec3>& v) {
    Vec3 s = Vec3::Zero();
    for (const Vec3& p : v) s += p;
    return Vec3(s / double(v.size()));
  };
  const double x0 = mean(dof->position.value()).x();
  Slide out;
  for (int i = 1; i <= 80; ++i) {
    scene->Step();
    EXPECT_EQ(euler->status.value(), "converged") << "step " << i;
    out.penetration = std::max(out.penetration, contact->penetration.value());
    if (i == 40 || i == 80) {
      const double x = mean(dof->position.value()).x() - x0;
      const double v = mean(dof->velocity.value()).x();
      (i == 40 ? out.x1 : out.x2) = x;
      (i == 40 ? out.v1 : out.v2) = v;
    }
  }
  out.contact_force = contact->contactForce.value();
  out.sliding = euler->slidingContacts.value();
  out.active = euler->activeContacts.value();
  return out;
}

TEST(CoulombFriction, ABlockSticksOnASlopeBelowTheFrictionAngle) {
  const double mu = 0.5;  // atan(mu) = 26.57 degrees
  for (double degrees : {15.0, 25.0}) {
    const Slide s = RunOnSlope(degrees, mu);
    const double theta = degrees * M_PI / 180;
    // No slip after it settles; what moved is the block's elastic shear under the friction
    // (the centroid of a layer sheared by tau = m g sin(theta) / A moves tau h / (2 G)), with
    // some partial slip at the edges of the face (Cattaneo-Mindlin), bounded here by twice it.
    const double shear = kMass * kG * std::sin(theta) / 4e-4 * 0.02 / (2 * 1e5 / 2.6);
    EXPECT_LT(std::abs(s.x2 - s.x1), 1e-3 * shear) << degrees;
    EXPECT_GT(s.x2, 0.8 * shear) << degrees;
    EXPECT_LT(s.x2, 2 * shear) << degrees;
    EXPECT_LT(std::abs(s.v2), 1e-5) << degrees;
    // At rest the support carries the weight: normal m g cos theta, friction m g sin theta.
    EXPECT_NEAR(s.contact_force.x(), -kMass * kG * std::sin(theta), 1e-3 * kMass * kG) << degrees;
    EXPECT_NEAR(s.contact_force.z(), kMass * kG * std::cos(theta), 1e-3 * kMass * kG) << degrees;
    EXPECT_GE(s.active, 14) << degrees;  // the bottom face's 16 nodes but a lifted corner
    EXPECT_LT(s.penetration, 1e-6) << degrees;
  }
}

TEST(CoulombFriction, ABlockSlidesAboveTheFrictionAngleAtTheRigidBodyAcceleration) {
  const double mu = 0.5;
  for (double degrees : {28.0, 35.0}) {
    const Slide s = RunOnSlope(degrees, mu);
    const double theta = degrees * M_PI / 180;
    const double a = kG * (std::sin(theta) - mu * std::cos(theta));
    const double measured = (s.v2 - s.v1) / 0.2;
    EXPECT_NEAR(measured, a, 0.02 * a) << degrees;
    std::cout << degrees << " degrees: a " << measured << " m/s^2, rigid block " << a << "\n";
    EXPECT_GT(s.x2, 0.4 * a * 0.4 * 0.4) << degrees;  // it moved down the slope
    EXPECT_EQ(s.sliding, s.active) << degrees;         // every contact on the cone
    EXPECT_LT(s.penetration, 1e-6) << degrees;
  }
}

TEST(CoulombFriction, WithoutFrictionTheBlockSlidesAtGSinTheta) {
  const Slide s = RunOnSlope(20.0, 0.0);
  const double a = kG * std::sin(20.0 * M_PI / 180);
  EXPECT_NEAR((s.v2 - s.v1) / 0.2, a, 0.01 * a);
  std::cout << "frictionless: a " << (s.v2 - s.v1) / 0.2 << " m/s^2, g sin theta " << a << "\n";
  EXPECT_NEAR(s.contact_force.x(), 0.0, 1e-12);
}

// Quasi-static: a block (20 x 20 x 10 mm, base fixed) under a rigid plate that moves down by d
// and sideways by s each step, from touching. With s / d small the top sticks to the plate
// (its nodes move sideways with it); with s / d large the plate slides on it, the friction at
// mu times the normal force; without friction there is no tangential force at all.
const char* kPlate = R"(<?xml version="1.0"?>
<Node name="root" dt="1" gravity="0 0 0">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <RegularGridTopology name="grid" n="5 5 3" min="-0.01 -0.01 0" max="0.01 0.01 0.01"/>
  <Node name="block">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="fem" youngModulus="1e5" poissonRatio="0.3" method="polar"/>
    <UniformMass name="mass" totalMass="0.004"/>
    <BoxROI name="base" position="@../grid.position" box="-1 -1 -1e-6 1 1 1e-6"/>
    <FixedConstraint name="fixed" indices="@base.indices"/>
    <BoxModel name="plate" halfExtents="0.03 0.03 0.005" translation="0 0 0.015"
              velocity="SIDE 0 -0.0002"/>
    <LagrangianContactResponse name="contact" topology="@../grid" models="@plate" friction="MU"/>
    <ContactStaticSolver name="newton" topology="@../grid" state="@dof" forceField="@fem"
                         mass="@mass" constraints="@fixed" responses="@contact"/>
  </Node>
</Node>
)";

struct Pressed {
  Vec3 force = Vec3::Zero();  // on the block
  double top_shift = 0;       // mean x displacement of the top nodes (m)
  int active = 0;
};

Pressed Press(double side, double mu, int steps) {
  auto scene = core::Scene::LoadString(
      Replace(Replace(kPlate, "SIDE", std::to_string(side)), "MU", std::to_string(mu)),
      "plate.xml");
  scene->Init();
  auto* newton = scene->Find<ContactStaticSolver>("block/newton");
  auto* contact = scene->Find<LagrangianContactResponse>("block/contact");
  auto* dof = scene->Find<fem::MechanicalObject>("block/dof");
  EXPECT_NE(newton, nullptr);
  if (newton == nullptr) return {};
  const std::vector<Vec3> rest = dof->position.value();
  for (int i = 1; i <= steps; ++i) {
    scene->Step();
    EXPECT_EQ(newton->status.value(), "converged") << "step " << i;
  }
  Pressed out;
  out.force = contact->contactForce.value();
  out.active = newton->activeContacts.value();
  int top = 0;
  for (std::size_t i = 0; i < rest.size(); ++i) {
    if (rest[i].z() < 0.01 - 1e-9) continue;
    out.top_shift += dof->position.value()[i].x() - rest[i].x();
    ++top;
  }
  out.top_shift /= top;
  return out;
}

TEST(CoulombFriction, QuasiStaticallyTheTopSticksToAPlateOrTheFrictionIsMuTimesTheNormalForce) {
  const int steps = 3;
  // The plate pushes the block down (-z) and drags it along +x.
  // Sticks: the top follows the plate sideways (to 1 %: the edges slip a little), the friction
  // is inside the cone.
  {
    const double s = 0.00002;
    const Pressed p = Press(s, 0.5, steps);
    const double normal = -p.force.z();
    EXPECT_EQ(p.active, 25);
    EXPECT_GT(normal, 0);
    EXPECT_NEAR(p.top_shift, s * steps, 1e-2 * s * steps);
    EXPECT_GT(p.force.x(), 0.0);
    EXPECT_LT(p.force.x(), 0.2 * 0.5 * normal);
    std::cout << "sticking: friction / normal " << p.force.x() / normal << "\n";
  }
  // Slides: every contact on the cone, so the friction is mu times the normal force but for the
  // part of each contact's slip that is not along x (the top spreads under the load), and the
  // top lags far behind the plate.
  {
    const double s = 0.001;
    const Pressed p = Press(s, 0.5, steps);
    const double normal = -p.force.z();
    const double friction = std::hypot(p.force.x(), p.force.y());
    EXPECT_LE(friction, 0.5 * normal * (1 + 1e-9));
    EXPECT_GT(friction, 0.99 * 0.5 * normal);
    EXPECT_LT(p.top_shift, 0.5 * s * steps);
    std::cout << "sliding: friction / normal " << friction / normal << ", top moved "
              << p.top_shift << " m of " << s * steps << "\n";
  }
  // Frictionless: no tangential force, whatever the plate does.
  {
    const Pressed p = Press(0.001, 0.0, steps);
    EXPECT_LT(std::hypot(p.force.x(), p.force.y()), 1e-12);
    EXPECT_LT(p.force.z(), 0);
  }
}

}  // namespace
}  // namespace pliant::contact

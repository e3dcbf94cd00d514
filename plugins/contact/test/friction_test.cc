// Implicit Euler with Lagrangian contacts and Coulomb friction: an elastic block on an inclined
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

TEST(CoulombFriction, TheQuasiStaticSolverRefusesFrictionWithTheFileAndLine) {
  const char* xml = R"(<?xml version="1.0"?>
<Node name="root" dt="1" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <RegularGridTopology name="grid" n="2 2 2" min="0 0 0" max="0.01 0.01 0.01"/>
  <MechanicalObject name="dof"/>
  <TetrahedronFEMForceField name="elastic" youngModulus="1e5" poissonRatio="0.3"/>
  <UniformMass name="mass" totalMass="0.001"/>
  <BoxModel name="support" halfExtents="0.1 0.1 0.01" translation="0 0 -0.01"/>
  <LagrangianContactResponse name="table" topology="@grid" models="@support"
                             friction="0.4"/>
  <ContactStaticSolver topology="@grid" state="@dof" forceField="@elastic" mass="@mass"
                       responses="@table"/>
</Node>
)";
  try {
    auto scene = core::Scene::LoadString(xml, "static_friction.xml");
    scene->Init();
    FAIL() << "accepted";
  } catch (const core::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("static_friction.xml:10"), std::string::npos) << what;
    EXPECT_NE(what.find("ContactEulerSolver"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace pliant::contact

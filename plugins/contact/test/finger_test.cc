// scenes/contact/finger_cylinder.xml: the S5FH's index finger closing by its motors on a soft
// cylinder held at both ends. The links' CAD meshes follow SchunkHand's link poses; the
// fingertip's link touches, after the first steps; every step's Coulomb problem converges
// with the surfaces held apart; each link takes the reaction of the forces it exerts.
#include "pliant/contact/components.h"
#include "pliant/contact/lagrangian.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "pliant/core/scene.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/fem/mesh_components.h"
#include "contact_test_util.h"

namespace pliant::contact {
namespace {


TEST(FingerOnCylinder, TheIndexFingerPressesTheCylinderThroughItsLinkMeshes) {
  const std::filesystem::path work = std::filesystem::path(::testing::TempDir()) / "finger";
  std::filesystem::create_directories(work);
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(work);  // the scene's CSV goes here
  auto scene = core::Scene::LoadFile(PLIANT_SOURCE_DIR "/scenes/contact/finger_cylinder.xml");
  scene->Init();
  auto* contact = scene->Find<LagrangianContactResponse>("object/contact");
  auto* newton = scene->Find<ContactEulerSolver>("object/euler");
  RigidMeshModel* links[3] = {scene->Find<RigidMeshModel>("object/l"),
                              scene->Find<RigidMeshModel>("object/p"),
                              scene->Find<RigidMeshModel>("object/t")};
  ASSERT_NE(contact, nullptr);
  ASSERT_NE(newton, nullptr);
  int first_distal = -1, first_middle = -1;
  double last_force = 0;
  for (int step = 1; step <= 20; ++step) {
    scene->Step();
    ASSERT_EQ(newton->status.value(), "converged") << "step " << step;
    EXPECT_LT(contact->penetration.value(), 1e-5) << "step " << step;
    // Each link takes minus the force it exerts; together they balance the object's.
    Vec3 sum = Vec3::Zero();
    for (RigidMeshModel* l : links) sum += l->force.value();
    const Vec3 on_object = contact->contactForce.value();
    EXPECT_LT((sum + on_object).norm(), 1e-9 * (1 + on_object.norm())) << "step " << step;
    if (first_distal < 0 && links[2]->contacts.value() > 0) first_distal = step;
    if (first_middle < 0 && links[1]->contacts.value() > 0) first_middle = step;
    last_force = on_object.norm();
  }
  std::filesystem::current_path(cwd);
  // The fingertip's link reaches the cylinder some steps into the closing; the proximal one
  // never does.
  EXPECT_GT(first_distal, 1);
  EXPECT_TRUE(first_middle < 0 || first_middle > first_distal);
  EXPECT_EQ(links[0]->contacts.value(), 0);
  // The finger pushes the cylinder away from the palm side it closes towards (+y) and the
  // object deforms: its middle moves, its fixed ends do not.
  EXPECT_GT(contact->contactForce.value().y(), 1.0);
  EXPECT_GT(last_force, 1.0);
  auto* dof = scene->Find<fem::MechanicalObject>("object/dof");
  const auto* mesh = scene->Find<fem::VolumeMeshComponent>("mesh");
  double moved = 0, ends = 0;
  for (std::size_t i = 0; i < dof->position.value().size(); ++i) {
    const double u = (dof->position.value()[i] - mesh->position.value()[i]).norm();
    const double x = mesh->position.value()[i].x();
    (std::abs(x + 0.045) < 1e-6 || std::abs(x + 0.005) < 1e-6 ? ends : moved) =
        std::max(std::abs(x + 0.045) < 1e-6 || std::abs(x + 0.005) < 1e-6 ? ends : moved, u);
  }
  EXPECT_EQ(ends, 0.0);
  EXPECT_GT(moved, 1e-3);
}

}  // namespace
}  // namespace pliant::contact

// scenes/contact/finger_cylinder.xml: the S5FH's index finger closing by its motors on a soft
// cylinder held at both ends. The links' CAD meshes follow SchunkHand's link poses; the
// fingertip's link touches, after the first steps; every step's Coulomb problem converges
// with the surfaces held apart; each link takes the reaction of the forces it exerts.
// scenes/contact/hand_cylinder.xml: the whole hand (23 link meshes, nine motors) closing on a
// longer cylinder, frictionless: every step's LCP is solved exactly with over a hundred
// contacts, the surfaces stay apart, the links' reactions balance the object's contact force,
// and the four fingers all hold it.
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

/// A bundled contact scene, initialised, run from a temporary folder (its CSV goes there).
std::unique_ptr<core::Scene> LoadInWorkFolder(const std::string& file) {
  const std::filesystem::path work =
      std::filesystem::path(::testing::TempDir()) / std::filesystem::path(file).stem();
  std::filesystem::create_directories(work);
  std::filesystem::current_path(work);
  auto scene = core::Scene::LoadFile(PLIANT_SOURCE_DIR "/scenes/contact/" + file);
  scene->Init();
  return scene;
}


TEST(FingerOnCylinder, TheIndexFingerPressesTheCylinderThroughItsLinkMeshes) {
  const auto cwd = std::filesystem::current_path();
  auto scene = LoadInWorkFolder("finger_cylinder.xml");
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

TEST(HandOnCylinder, TheWholeHandClosesOnTheCylinderWithOverAHundredContacts) {
  const auto cwd = std::filesystem::current_path();
  auto scene = LoadInWorkFolder("hand_cylinder.xml");
  auto* contact = scene->Find<LagrangianContactResponse>("object/contact");
  auto* euler = scene->Find<ContactEulerSolver>("object/euler");
  auto* dof = scene->Find<fem::MechanicalObject>("object/dof");
  ASSERT_NE(contact, nullptr);
  std::vector<RigidMeshModel*> links;
  for (const std::string& name : {"c1", "c5", "c6", "c11", "c13", "c14", "c15", "c16", "c17",
                                  "c18", "c19", "c20", "c21", "c22", "c23", "c24", "c25", "c26",
                                  "c27", "c28", "c29", "c30", "c31"}) {
    links.push_back(scene->Find<RigidMeshModel>("object/" + name));
    ASSERT_NE(links.back(), nullptr) << name;
  }
  const std::vector<Vec3> start = dof->position.value();
  int most = 0;
  for (int step = 1; step <= 40; ++step) {
    scene->Step();
    ASSERT_EQ(euler->status.value(), "converged") << "step " << step;
    EXPECT_LT(contact->penetration.value(), 1e-9) << "step " << step;
    Vec3 sum = Vec3::Zero();
    for (RigidMeshModel* l : links) sum += l->force.value();
    const Vec3 on_object = contact->contactForce.value();
    EXPECT_LT((sum + on_object).norm(), 1e-9 * (1 + on_object.norm())) << "step " << step;
    most = std::max(most, contact->contacts.value());
  }
  std::filesystem::current_path(cwd);
  EXPECT_GT(most, 100);
  // Every finger touches at the end: index (links 17-19: c17-c19), middle (c20-c23), ring
  // (c24-c27), pinky (c28-c31).
  auto touching = [&](int first, int last) {
    int n = 0;
    for (RigidMeshModel* l : links) {
      const int id = std::stoi(l->name().substr(1));
      if (id >= first && id <= last) n += l->contacts.value();
    }
    return n;
  };
  EXPECT_GT(touching(17, 19), 0);
  EXPECT_GT(touching(20, 23), 0);
  EXPECT_GT(touching(24, 27), 0);
  EXPECT_GT(touching(28, 31), 0);
  // The held ends stay; the middle of the cylinder moves.
  auto* end0 = scene->Find<fem::FixedConstraint>("object/fixed0");
  for (int i : end0->indices.value()) EXPECT_EQ(dof->position.value()[i], start[i]);
  double moved = 0;
  for (std::size_t i = 0; i < start.size(); ++i)
    moved = std::max(moved, (dof->position.value()[i] - start[i]).norm());
  EXPECT_GT(moved, 1e-3);
}

}  // namespace
}  // namespace pliant::contact

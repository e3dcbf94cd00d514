// The inverse components from XML: a reachable goal is reached on the nonlinear FEM, an
// unreachable one stops at the force limits, bad input is refused with file:line messages, the
// two-rate loop is deterministic and runs threaded, and the paper's scene runs.
#include "pliant/inverse/components.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>

#include "pliant/core/animation_loops.h"
#include "pliant/core/error.h"
#include "pliant/core/scene.h"

namespace pliant::inverse {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

// A cylinder (r 2 cm, h 6 cm, 5 x 5 x 7 nodes, index i + 5 (j + 5 k)) held at its base; three
// fingertips: (4, 2, 4) = 114 at +x, (0, 1, 5) = 130 and (0, 3, 3) = 90 on the -x side; one
// effector, the top centre (2, 2, 6) = 162, on all three axes: 3 rows for 3 forces.
std::string SceneXml(const std::string& loop, const std::string& effector_attrs,
                     const std::string& actuator_attrs = "maxForce=\"1\"") {
  return R"(<?xml version="1.0"?>
<Node name="root" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  )" + loop + R"(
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
    <ForcePointActuator name="a0" index="114" )" + actuator_attrs + R"(/>
    <ForcePointActuator name="a1" index="130" )" + actuator_attrs + R"(/>
    <ForcePointActuator name="a2" index="90" )" + actuator_attrs + R"(/>
    <PositionEffector name="top" indices="162" )" + effector_attrs + R"(/>
    <QPInverseSolver name="qp" model="@/object/fem"/>
  </Node>
</Node>
)";
}

std::string LoadError(const std::string& xml) {
  try {
    auto scene = core::Scene::LoadString(xml, "inverse.xml");
    scene->Init();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(InverseComponents, AReachableGoalIsReachedOnTheFem) {
  // a2 presses down on the top surface (1, 2, 6) = 161 instead, so that all three axes of the
  // top centre are controlled by three forces.
  std::string xml = SceneXml("", "target=\"0 0 0.06\"");
  xml.replace(xml.find("index=\"90\""), 10, "index=\"161\" direction=\"0 0 -1\"");
  auto scene = core::Scene::LoadString(xml, "inverse.xml");
  scene->Init();
  auto* fem = scene->Find<InverseFemSolver>("object/fem");
  auto* qp = scene->Find<QPInverseSolver>("control/qp");
  auto* top = scene->Find<PositionEffector>("control/top");
  ASSERT_NE(fem, nullptr);
  // Directions: the inward normal, or the one given.
  EXPECT_TRUE(scene->Find<ForcePointActuator>("control/a0")->appliedDirection.value().isApprox(
      Vec3(-1, 0, 0), 1e-12));
  EXPECT_TRUE(scene->Find<ForcePointActuator>("control/a2")->appliedDirection.value().isApprox(
      Vec3(0, 0, -1), 1e-15));
  // The goal: from the equilibrium under gravity, 1.5 mm along -x, 0.5 mm along +y, 0.3 mm
  // down (a0 pushes -x, a1 pushes +x +y, a2 down).
  ASSERT_TRUE(scene->Step().ok);  // the FEM runs first: this is the equilibrium under gravity
  const Vec3 sagged = scene->Find<fem::MechanicalObject>("object/dof")->position.value()[162];
  EXPECT_LT(sagged.z(), 0.06);  // gravity
  const Vec3 target = sagged + Vec3(-1.5e-3, 0.5e-3, -0.3e-3);
  top->target.set({target});
  std::vector<double> lin_errors;
  for (int k = 0; k < 8; ++k) {
    ASSERT_TRUE(scene->Step().ok) << fem->state_message();
    EXPECT_EQ(fem->status.value(), "converged") << k;
    EXPECT_EQ(qp->status.value(), "optimal") << k;
    lin_errors.push_back(fem->linearizationError.value());
  }
  // The state after step k is the equilibrium under the forces of step k - 1.
  const Vec3 p = scene->Find<fem::MechanicalObject>("object/dof")->position.value()[162];
  EXPECT_LT((p - target).norm(), 1e-9) << (p - target).transpose();
  EXPECT_LT((top->position.value()[0] - target).norm(), 1e-9);
  EXPECT_LT(top->errorNorm.value(), 1e-9);
  EXPECT_LT(qp->residual.value(), 1e-9);
  // The first applied forces were predicted from the rest linearisation: a real error, then
  // Gauss-Newton drives it to round-off.
  EXPECT_GT(lin_errors[1], 1e-8);
  EXPECT_LT(lin_errors.back(), 1e-10);
  // Forces are pushes within bounds; outputs agree with each other.
  for (int i = 0; i < 3; ++i) {
    const auto* a = scene->Find<ForcePointActuator>("control/a" + std::to_string(i));
    EXPECT_GE(a->force.value(), 0.0);
    EXPECT_LE(a->force.value(), 1.0);
    EXPECT_EQ(a->force.value(), qp->lambda.value()[i]);
    EXPECT_EQ(a->displacement.value(), qp->delta.value()[i]);
  }
  EXPECT_GT(qp->lambda.value()[0], 0.0);  // a0 pushes the top towards -x
  EXPECT_GT(qp->lambda.value()[2], 0.0);  // a2 presses it down
}

TEST(InverseComponents, AnUnreachableGoalStopsAtTheForceLimit) {
  // 3 cm along -x: beyond what 0.05 N can do. a0 (the only finger pushing -x) saturates.
  auto scene = core::Scene::LoadString(
      SceneXml("", "target=\"-0.03 0 0.06\" weight=\"1 0 0\"", "maxForce=\"0.05\""),
      "inverse.xml");
  scene->Init();
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(scene->Step().ok);
  auto* qp = scene->Find<QPInverseSolver>("control/qp");
  EXPECT_EQ(qp->status.value(), "optimal");
  EXPECT_NEAR(qp->lambda.value()[0], 0.05, 1e-12);
  EXPECT_NEAR(qp->lambda.value()[1], 0.0, 1e-12);  // pushing +x would only add error
  EXPECT_NEAR(qp->lambda.value()[2], 0.0, 1e-12);
  EXPECT_GT(qp->residual.value(), 0.02);
}

TEST(InverseComponents, BadInputIsRefusedWithFileAndLine) {
  const std::string ok_effector = "target=\"0 0 0.06\"";
  // An effector vertex that does not exist (line 22 holds the effector).
  std::string m = LoadError(SceneXml("", "target=\"0 0 0.06\"").replace(
      SceneXml("", ok_effector).find("indices=\"162\""), 13, "indices=\"999\""));
  EXPECT_NE(m.find("inverse.xml:21: error: PositionEffector '/control/top': index 999 out of "
                   "range [0, 175)"),
            std::string::npos)
      << m;
  m = LoadError(SceneXml("", ok_effector, "direction=\"0 0 0\""));
  EXPECT_NE(m.find("inverse.xml:18: error: ForcePointActuator '/control/a0': direction is zero"),
            std::string::npos)
      << m;
  m = LoadError(SceneXml("", ok_effector, "minForce=\"2\" maxForce=\"1\""));
  EXPECT_NE(m.find("inverse.xml:18: error: ForcePointActuator '/control/a0': minForce = 2 > "
                   "maxForce = 1"),
            std::string::npos)
      << m;
  m = LoadError(SceneXml("", "target=\"@/control/nothing.position\""));
  EXPECT_NE(m.find("inverse.xml:21: error:"), std::string::npos) << m;
  EXPECT_NE(m.find("nothing"), std::string::npos) << m;
  m = LoadError(SceneXml("", "target=\"0 0 0.06  0 0 0.05\""));
  EXPECT_NE(m.find("inverse.xml:21: error: PositionEffector '/control/top': target has 2 points "
                   "for 1 indices"),
            std::string::npos)
      << m;
  auto with_a0 = [&](const std::string& attrs) {
    std::string xml = SceneXml("", ok_effector);
    return xml.replace(xml.find("index=\"114\""), 11, attrs);
  };
  m = LoadError(with_a0("index=\"62\""));  // an interior vertex
  EXPECT_NE(m.find("inverse.xml:18: error: ForcePointActuator '/control/a0': vertex 62 is not "
                   "on the boundary surface"),
            std::string::npos)
      << m;
  m = LoadError(with_a0("triangle=\"1 2\""));
  EXPECT_NE(m.find("triangle has 2 indices, expected 3"), std::string::npos) << m;
  m = LoadError(SceneXml("", "target=\"0 0 0.06\" weight=\"0 0 0\""));
  EXPECT_NE(m.find("inverse.xml:21: error: PositionEffector '/control/top': weight = 0 0 0 "
                   "controls no axis"),
            std::string::npos)
      << m;
}

TEST(InverseComponents, TwoRateLoopIsDeterministicAndTheQpTracksAMovingTarget) {
  const std::string loop =
      "<MultiRateAnimationLoop subloops=\"object control\" rates=\"50 600\"/>";
  // x and y controlled (2 rows, 3 forces: the QP picks one of the optimal force sets).
  const std::string traj_effector = "target=\"@trajectory.position\" weight=\"1 1 0\"";
  std::string xml = SceneXml(loop, traj_effector);
  xml.replace(xml.find("    <ForcePointActuator name=\"a0\""), 0,
              "    <TargetTrajectory name=\"trajectory\" times=\"0 0.2\" "
              "waypoints=\"0 0 0.0596  -0.002 0 0.0596\"/>\n");
  auto run = [&]() {
    auto scene = core::Scene::LoadString(xml, "inverse.xml");
    scene->Init();
    for (int k = 0; k < 240; ++k) EXPECT_TRUE(scene->Step().ok);
    auto* loop_c = scene->Find<core::MultiRateAnimationLoop>("MultiRateAnimationLoop");
    EXPECT_EQ(loop_c->tickCounts.value(), (std::vector<int>{20, 240}));
    EXPECT_EQ(scene->Find<QPInverseSolver>("control/qp")->solves.value(), 240);
    EXPECT_EQ(scene->Find<InverseFemSolver>("object/fem")->updates.value(), 20);
    return std::make_pair(scene->Find<fem::MechanicalObject>("object/dof")->position.value(),
                          scene->Find<QPInverseSolver>("control/qp")->lambda.value());
  };
  const auto a = run();
  const auto b = run();
  EXPECT_EQ(a.first, b.first);  // bitwise
  EXPECT_EQ(a.second, b.second);
  // At 0.4 s the target has held -2 mm for 0.2 s: the top centre is there.
  EXPECT_LT((a.first[162] - Vec3(-0.002, 0, 0.0596)).head<2>().norm(), 1e-6);
}

TEST(InverseComponents, TheQpLoopRunsInItsOwnThread) {
  const std::string loop =
      "<MultiRateAnimationLoop subloops=\"object control\" rates=\"50 600\" threaded=\"true\" "
      "pacing=\"free\"/>";
  auto scene = core::Scene::LoadString(SceneXml(loop, "target=\"-0.001 0 0.0596\" weight=\"1 1 0\""), "inverse.xml");
  scene->Init();
  auto* dof = scene->Find<fem::MechanicalObject>("object/dof");
  auto error = [&]() { return (dof->position.value()[162] - Vec3(-0.001, 0, 0.0596)).head<2>().norm(); };
  // 10 FEM updates, more if needed: on a loaded machine the QP thread may miss the interval
  // between two updates (then an update applies the same lambda again: one iteration lost).
  int steps = 0;
  for (; steps < 120 || (error() >= 1e-6 && steps < 1200); ++steps) ASSERT_TRUE(scene->Step().ok);
  scene->loop().Stop();
  auto* loop_c = scene->Find<core::MultiRateAnimationLoop>("MultiRateAnimationLoop");
  const auto rates = loop_c->achievedRates.value();
  ASSERT_EQ(rates.size(), 2u);
  EXPECT_GT(rates[1], 0.0);
  auto* qp = scene->Find<QPInverseSolver>("control/qp");
  EXPECT_GT(qp->solves.value(), 0);
  EXPECT_EQ(scene->Find<InverseFemSolver>("object/fem")->updates.value(), (steps + 11) / 12);
  // Free-running, the QP loop ticks far more often than the FEM (each FEM tick takes ms).
  EXPECT_GT(loop_c->tickCounts.value()[1], loop_c->tickCounts.value()[0]);
  EXPECT_LT(error(), 1e-6);
}

TEST(InverseComponents, ATriangleActuatorPushesAlongItsFaceNormal) {
  // A boundary triangle at vertex 114 (from the topology's outward triangles), its centroid.
  std::string xml = SceneXml("", "target=\"-0.001 0 0.0596\" weight=\"1 0 0\"");
  auto probe = core::Scene::LoadString(xml, "inverse.xml");
  probe->Init();
  auto* grid = probe->Find<fem::CylinderGridTopology>("grid");
  std::array<int, 3> tri{-1, -1, -1};
  for (const auto& t : grid->triangles.value())
    if (t[0] == 114 || t[1] == 114 || t[2] == 114) tri = t;
  ASSERT_GE(tri[0], 0);
  const auto& p = grid->position.value();
  const Vec3 outward = (p[tri[1]] - p[tri[0]]).cross(p[tri[2]] - p[tri[0]]).normalized();
  xml.replace(xml.find("index=\"114\""), 11,
              "triangle=\"" + std::to_string(tri[2]) + " " + std::to_string(tri[0]) + " " +
                  std::to_string(tri[1]) + "\"");
  auto scene = core::Scene::LoadString(xml, "inverse.xml");
  scene->Init();
  auto* a0 = scene->Find<ForcePointActuator>("control/a0");
  EXPECT_TRUE(a0->appliedDirection.value().isApprox(-outward, 1e-12))
      << a0->appliedDirection.value().transpose() << " vs " << outward.transpose();
  EXPECT_GT(outward.x(), 0.5);  // a side face of the +x side points mostly along +x
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(scene->Step().ok);
  EXPECT_EQ(scene->Find<QPInverseSolver>("control/qp")->status.value(), "optimal");
  EXPECT_GT(a0->force.value(), 0.0);  // the triangle point pushes the top towards -x
  EXPECT_LT(scene->Find<PositionEffector>("control/top")->errorNorm.value(), 1e-8);
}

TEST(InverseComponents, ResetReplaysTheSameRun) {
  auto scene = core::Scene::LoadString(SceneXml("", "target=\"-0.001 0.0005 0.0596\" weight=\"1 1 0\""),
                                       "inverse.xml");
  scene->Init();
  auto run = [&]() {
    for (int k = 0; k < 4; ++k) EXPECT_TRUE(scene->Step().ok);
    return std::make_pair(scene->Find<fem::MechanicalObject>("object/dof")->position.value(),
                          scene->Find<QPInverseSolver>("control/qp")->lambda.value());
  };
  const auto first = run();
  scene->Reset();
  EXPECT_EQ(scene->Find<InverseFemSolver>("object/fem")->updates.value(), 0);
  const auto second = run();
  EXPECT_EQ(first.first, second.first);
  EXPECT_EQ(first.second, second.second);
}

TEST(InverseComponents, TrajectoryFromACsvBesideTheScene) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "pliant_inverse_traj";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "goal.csv") << "t,x,y,z\n0, 0 0 0.06\n1, 0.002 0 0.05\n";
  const std::string xml = R"(<?xml version="1.0"?>
<Node name="root" dt="0.25">
  <RequiredPlugin name="inverse"/>
  <TargetTrajectory name="trajectory" filename="goal.csv"/>
  <TargetTrajectory name="missing" filename="nope.csv"/>
</Node>
)";
  try {
    auto scene = core::Scene::LoadString(xml, (dir / "scene.xml").string(), dir.string());
    scene->Init();
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.xml:5: error: TargetTrajectory '/missing': "
                                         "filename: cannot read"),
              std::string::npos)
        << e.what();
  }
  std::string ok = xml;
  const std::string missing = "  <TargetTrajectory name=\"missing\" filename=\"nope.csv\"/>\n";
  ok.erase(ok.find(missing), missing.size());
  auto scene = core::Scene::LoadString(ok, (dir / "scene.xml").string(), dir.string());
  scene->Init();
  auto* t = scene->Find<TargetTrajectory>("trajectory");
  EXPECT_TRUE(t->position.value()[0].isApprox(Vec3(0, 0, 0.06)));
  scene->Step();  // the target at the end of the step, t = 0.25
  EXPECT_TRUE(t->position.value()[0].isApprox(Vec3(0.0005, 0, 0.0575)));
}

TEST(InverseComponents, EveryFieldHasHelp) {
  ForcePointActuator a;
  PositionEffector e;
  TargetTrajectory t;
  InverseFemSolver f;
  QPInverseSolver q;
  for (const core::Component* c :
       std::initializer_list<const core::Component*>{&a, &e, &t, &f, &q}) {
    for (const core::BaseField* field : c->fields()) EXPECT_FALSE(field->help().empty()) << field->name();
  }
}

}  // namespace
}  // namespace pliant::inverse

namespace pliant::inverse {
namespace {

TEST(InverseComponents, ThePaperSceneTracksItsTrajectory) {
  // scenes/paper/inverse_cylinder.xml without its pictures, the first 1.5 s (the +6 mm bend and
  // half of the way to +4 mm in y): forces within bounds, effectors within 0.3 mm of the moving
  // target (the QP's residual: 3 vertices x 2 axes for 3 forces is not square), linearisation
  // error of the applied forces below 2 um.
  std::ifstream in(PLIANT_SOURCE_DIR "/scenes/paper/inverse_cylinder.xml");
  std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  xml = std::regex_replace(xml, std::regex("<Snapshot[^>]*/>"), "");
  xml = std::regex_replace(xml, std::regex("file=\"inverse_cylinder.csv\""),
                           "file=\"" PLIANT_BINARY_DIR "/inverse_cylinder_test.csv\"");
  auto scene = core::Scene::LoadString(xml, PLIANT_SOURCE_DIR "/scenes/paper/inverse_cylinder.xml");
  scene->Init();
  auto* qp = scene->Find<QPInverseSolver>("control/qp");
  auto* rim = scene->Find<PositionEffector>("control/rim");
  double worst_error = 0, worst_lin = 0, max_force = 0, bend_x = 0;
  for (int k = 0; k < 900; ++k) {
    ASSERT_TRUE(scene->Step().ok) << k;
    if (k + 1 == 750) bend_x = rim->position.value()[0].x();  // t = 1.25 s
    if (k < 12) continue;
    worst_error = std::max(worst_error, rim->errorNorm.value());
    worst_lin = std::max(worst_lin, qp->linearizationError.value());
    for (double f : qp->lambda.value()) max_force = std::max(max_force, f);
    ASSERT_EQ(qp->status.value(), "optimal") << k;
  }
  EXPECT_LT(worst_error, 3e-4);
  EXPECT_LT(worst_lin, 2e-6);
  EXPECT_GT(max_force, 0.05);  // the fingers did work
  EXPECT_LE(max_force, 1.5);
  // At 1.25 s the target is the +6 mm bend: the rim is there to within the residual.
  EXPECT_GT(bend_x, 0.0212132 + 0.0057);
}

}  // namespace
}  // namespace pliant::inverse

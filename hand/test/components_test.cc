// The hand plugin loaded the way a user loads it (<RequiredPlugin name="hand"/>).
#include "pliant/hand/components.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

#include "hand_test_util.h"
#include "pliant/core/plugin.h"
#include "pliant/core/registry.h"
#include "pliant/core/scene.h"

namespace pliant::hand {
namespace {

using core::Scene;
using ::testing::HasSubstr;

class HandComponentsTest : public ::testing::Test {
 protected:
  void SetUp() override { setenv("PLIANT_PLUGIN_PATH", HAND_PLUGIN_DIR, 1); }

  // Targets: the thumb, index and middle tips at motors `m_goal` (reachable).
  static std::string TargetText(const Eigen::VectorXd& m_goal) {
    KinematicsData data(test::RightHand());
    ComputeFingertipKinematics(test::RightHand(), m_goal, &data);
    std::ostringstream out;
    out.precision(17);
    for (int f = 0; f < 3; ++f) {
      out << data.p_WT(0, f) << " " << data.p_WT(1, f) << " " << data.p_WT(2, f) << "  ";
    }
    return out.str();
  }

  static std::unique_ptr<Scene> Load(const std::string& body,
                                     const std::string& file = "hand.xml") {
    return Scene::LoadString(
        "<Node dt='0.01'>\n<RequiredPlugin name='hand'/>\n" + body + "</Node>\n", file);
  }
};

std::string InitError(std::unique_ptr<Scene> scene) {
  try {
    scene->Init();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST_F(HandComponentsTest, ClikSceneReachesThumbIndexMiddleTargets) {
  const Eigen::VectorXd m_goal = Eigen::VectorXd::Constant(9, 0.45);
  auto scene = Load(
      "<SchunkHand name='svh'/>\n"
      "<FingertipTargets name='targets' fingers='thumb index middle' positions='" +
      TargetText(m_goal) +
      "'/>\n"
      "<CLIKController name='clik' hand='@svh' targets='@targets'/>\n");
  scene->Init();
  EXPECT_EQ(scene->FindField("svh.fingertipNames")->ValueString(), "thumb index middle ring pinky");
  auto* clik = scene->Find<CLIKController>("clik");
  ASSERT_NE(clik, nullptr);
  ASSERT_TRUE(scene->Step().ok);
  const double e0 = clik->maxError();  // from the open hand: centimetres
  for (int i = 0; i < 500; ++i) ASSERT_TRUE(scene->Step().ok);
  EXPECT_LT(clik->maxError(), 1e-4) << scene->FindField("clik.fingerErrors")->ValueString();
  EXPECT_LT(clik->centroidError(), 1e-4);
  EXPECT_EQ(clik->fingerErrors().size(), 3u);
  EXPECT_GT(e0, 0.01);
  // (The RequiredPlugin element takes the name 'hand', so the hand is called 'svh' here.)
  // The ring and pinky motors (channels 6, 7) held; the hand's outputs follow its motors.
  auto* hand = scene->Find<SchunkHand>("svh");
  EXPECT_EQ(hand->motorPositions()[6], 0.0);
  EXPECT_EQ(hand->motorPositions()[7], 0.0);
  EXPECT_EQ(hand->linkPositions().size(), 32u);
  EXPECT_EQ(hand->jointPositions().size(), 20u);
  EXPECT_TRUE(hand->fingertipPositions()[1].isApprox(hand->kinematics().p_WT.col(1)));
  // Reset brings back the open hand.
  scene->Reset();
  EXPECT_TRUE(hand->motor_positions().isZero());
  EXPECT_NEAR(hand->fingertipPositions()[2].z(), 0.2145, 1e-4);
}

TEST_F(HandComponentsTest, ClikThroughSimulatedDriver) {
  const Eigen::VectorXd m_goal = Eigen::VectorXd::Constant(9, 0.35);
  auto scene = Load(
      "<SchunkHand name='svh'/>\n"
      "<FingertipTargets name='targets' fingers='thumb index middle' positions='" +
      TargetText(m_goal) +
      "'/>\n"
      "<CLIKController name='clik' hand='@svh' targets='@targets' method='dls' "
      "gain='10' driverTimeConstant='0.03' driverDelay='0.002' "
      "encoderNoise='1e-5' seed='3'/>\n");
  scene->Init();
  for (int i = 0; i < 400; ++i) ASSERT_TRUE(scene->Step().ok);
  EXPECT_LT(scene->Find<CLIKController>("clik")->maxError(), 1e-4);
}

TEST_F(HandComponentsTest, FingertipPointsAndReinit) {
  auto scene = Load(
      "<SchunkHand name='svh' fingertipPoints='0.01 0 0  0.01 0 0  0.01 0 0  0.01 0 0  0.01 0 "
      "0'/>\n"
      "<FingertipTargets name='targets' fingers='index' positions='-0.02 0.0 0.19'/>\n"
      "<CLIKController name='clik' hand='@svh' targets='@targets'/>\n");
  scene->Init();
  auto* hand = scene->Find<SchunkHand>("svh");
  for (const Fingertip& tip : hand->model().fingertips()) {
    EXPECT_EQ(tip.p_LT, Eigen::Vector3d(0.01, 0, 0));
  }
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(scene->Step().ok);
  // Changing a model field reloads the model; the controller rebuilds on its next step.
  scene->SetField("svh.tightenMotorLimits", "true");
  EXPECT_NEAR(hand->model().motors()[8].upper, 0.28833 / 0.5, 1e-12);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(scene->Step().ok);
  EXPECT_GT(scene->Find<CLIKController>("clik")->maxError(), 0.0);
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh' fingertipPoints='0 0 0'/>\n")),
              HasSubstr("hand.xml:3: error: SchunkHand '/svh': fingertipPoints has 1 points, "
                        "expected 5 (one per fingertip)"));
}

TEST_F(HandComponentsTest, EveryFieldHasHelp) {
  core::LoadPlugin("hand");
  for (const char* name : {"SchunkHand", "FingertipTargets", "CLIKController"}) {
    const core::ComponentInfo* info = core::ComponentRegistry::Global().Find(name);
    ASSERT_NE(info, nullptr) << name;
    EXPECT_EQ(info->plugin, "hand");
    EXPECT_FALSE(info->description.empty());
    const auto component = info->create();
    for (const core::BaseField* f : component->fields()) {
      EXPECT_FALSE(f->help().empty()) << name << "." << f->name();
    }
    for (const core::BaseLink* l : component->links()) {
      EXPECT_FALSE(l->help().empty()) << name << "." << l->name();
    }
  }
}

TEST_F(HandComponentsTest, BadInputIsReportedWithTheSceneLine) {
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh' motorPositions='0 0 0'/>\n")),
              HasSubstr("hand.xml:3: error: SchunkHand '/svh': motorPositions has 3 values, "
                        "expected 9 (one per motor)"));
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh' motorPositions='2 0 0 0 0 0 0 0 0'/>\n")),
              HasSubstr("motorPositions[0] = 2 rad for 'Right_Hand_Thumb_Flexion' is outside "
                        "its limits [0, 0.9704]"));
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh' urdf='missing.urdf'/>\n", "/tmp/s.xml")),
              HasSubstr("/tmp/s.xml:3: error: SchunkHand '/svh': cannot load the hand model: "
                        "/tmp/missing.urdf: error: cannot open URDF file"));
  EXPECT_THAT(
      InitError(Load("<SchunkHand name='svh'/>\n"
                     "<FingertipTargets name='t' fingers='thumb little' positions='0 0 0 0 0 0'/>\n"
                     "<CLIKController name='clik' hand='@svh' targets='@t'/>\n")),
      HasSubstr("hand.xml:4: error: FingertipTargets '/t': no fingertip named 'little' on "
                "SchunkHand '/svh'; the fingertips are 'thumb', 'index', 'middle', 'ring', "
                "'pinky'"));
  EXPECT_THAT(
      InitError(Load("<SchunkHand name='svh'/>\n"
                     "<FingertipTargets name='t' fingers='thumb index' positions='0 0 0'/>\n"
                     "<CLIKController name='clik' hand='@svh' targets='@t'/>\n")),
      HasSubstr("hand.xml:4: error: FingertipTargets '/t': positions has 1 points but fingers "
                "names 2 fingers"));
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh'/>\n"
                             "<FingertipTargets name='t' fingers='thumb' positions='0 0 0'/>\n"
                             "<CLIKController name='clik' hand='@svh' targets='@t' "
                             "velocityLimits='1 2'/>\n")),
              HasSubstr("hand.xml:5: error: CLIKController '/clik': velocityLimits has 2 values, "
                        "expected 9 (one per motor) or none"));
}

TEST_F(HandComponentsTest, MotorTrajectoryInterpolatesTheMotorsInTimeAndHoldsThem) {
  auto scene = Load(
      "<SchunkHand name='svh'/>\n"
      "<MotorTrajectory name='close' hand='@svh' times='0.02 0.06'\n"
      "  positions='0 0 0.2 0.1 0 0 0 0 0   0.4 0 0.6 0.5 0 0 0 0 0.2'/>\n");
  scene->Init();
  auto* hand = scene->Find<SchunkHand>("svh");
  ASSERT_NE(hand, nullptr);
  // Each step sets the positions at its end: held before the first waypoint, linear between,
  // held after the last.
  const double expected[][2] = {{0.01, 0.2}, {0.02, 0.2}, {0.03, 0.3}, {0.04, 0.4},
                                {0.05, 0.5}, {0.06, 0.6}, {0.07, 0.6}};
  for (const auto& e : expected) {
    scene->Step();
    EXPECT_NEAR(hand->motorPositions()[2], e[1], 1e-12) << "t " << e[0];
    EXPECT_NEAR(hand->motorPositions()[0], e[1] - 0.2, 1e-12) << "t " << e[0];
  }
  // The fingertips follow the motors (forward kinematics of the last positions).
  KinematicsData data(test::RightHand());
  ComputeFingertipKinematics(test::RightHand(), hand->motor_positions(), &data);
  EXPECT_LT((hand->fingertipPositions()[1] - data.p_WT.col(1)).norm(), 1e-12);
}

TEST_F(HandComponentsTest, MotorTrajectoryBadInputIsReportedWithTheSceneLine) {
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh'/>\n"
                             "<MotorTrajectory name='m' hand='@svh' times='0 1' "
                             "positions='0 0 0 0 0 0 0 0 0'/>\n")),
              HasSubstr("hand.xml:4: error: MotorTrajectory '/m': positions has 9 values, "
                        "expected motors x times = 9 x 2 = 18"));
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh'/>\n"
                             "<MotorTrajectory name='m' hand='@svh' times='1 1' "
                             "positions='0 0 0 0 0 0 0 0 0  0 0 0 0 0 0 0 0 0'/>\n")),
              HasSubstr("times[1] = 1 s does not follow times[0] = 1 s"));
  EXPECT_THAT(InitError(Load("<SchunkHand name='svh'/>\n"
                             "<MotorTrajectory name='m' hand='@svh' times='0' "
                             "positions='2 0 0 0 0 0 0 0 0'/>\n")),
              HasSubstr("waypoint 0 (t = 0 s): motor 0 'Right_Hand_Thumb_Flexion' = 2 rad is "
                        "outside its limits [0, 0.9704]"));
}

}  // namespace
}  // namespace pliant::hand

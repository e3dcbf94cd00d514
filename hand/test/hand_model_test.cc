#include "pliant/hand/hand_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "hand_test_util.h"
#include "pliant/core/error.h"
#include "pliant/hand/kinematics.h"
#include "pliant/hand/s5fh.h"

namespace pliant::hand {
namespace {

using test::DataDir;
using test::LeftHand;
using test::RightHand;
using ::testing::HasSubstr;

// Reads s5fh_synergy.csv: header "joint,<9 channels>", then 20 rows "name,<9 numbers>".
struct SynergyCsv {
  std::vector<std::string> channels;
  std::vector<std::string> joints;
  Eigen::MatrixXd S;
};

SynergyCsv ReadSynergyCsv(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  SynergyCsv csv;
  std::string line, cell;
  std::getline(in, line);
  std::stringstream header(line);
  std::getline(header, cell, ',');
  while (std::getline(header, cell, ',')) csv.channels.push_back(cell);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream row(line);
    std::getline(row, cell, ',');
    csv.joints.push_back(cell);
    rows.emplace_back();
    while (std::getline(row, cell, ',')) rows.back().push_back(std::stod(cell));
  }
  csv.S.resize(rows.size(), csv.channels.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    for (size_t k = 0; k < rows[i].size(); ++k) csv.S(i, k) = rows[i][k];
  }
  return csv;
}

TEST(HandModelTest, S5fhSizesAndChannelOrder) {
  const HandModel& model = RightHand();
  EXPECT_EQ(model.num_joints(), 20);
  EXPECT_EQ(model.num_motors(), 9);
  EXPECT_EQ(model.num_fingertips(), 5);
  EXPECT_EQ(model.synergy_matrix().rows(), 20);
  EXPECT_EQ(model.synergy_matrix().cols(), 9);
  for (int k = 0; k < 9; ++k) {
    EXPECT_EQ(model.motors()[k].name, "Right_Hand_" + std::string(s5fh::kChannelNames[k]));
    // The driver ranges agree with the URDF limits to ~0.005 rad (README).
    EXPECT_NEAR(model.motors()[k].upper, s5fh::kChannelRange[k], 0.006);
    EXPECT_EQ(model.motors()[k].lower, 0.0);
  }
  EXPECT_TRUE(model.synergy_offset().isZero());
}

void ExpectSynergyMatchesCsv(const HandModel& model, const std::string& prefix) {
  const SynergyCsv csv = ReadSynergyCsv(DataDir() + "/s5fh_synergy.csv");
  ASSERT_EQ(csv.S.rows(), 20);
  ASSERT_EQ(csv.S.cols(), 9);
  Eigen::MatrixXd S_from_model(20, 9);
  for (int r = 0; r < 20; ++r) {
    const int i = model.JointIndex(prefix + csv.joints[r]);
    ASSERT_GE(i, 0) << csv.joints[r];
    for (int c = 0; c < 9; ++c) {
      const int k = model.MotorIndex(prefix + csv.channels[c]);
      ASSERT_GE(k, 0) << csv.channels[c];
      S_from_model(r, c) = model.synergy_matrix()(i, k);
    }
  }
  EXPECT_TRUE(S_from_model.isApprox(csv.S, 1e-12)) << S_from_model << "\nvs\n" << csv.S;
  EXPECT_EQ((S_from_model.array() != 0).count(), (csv.S.array() != 0).count());
}

TEST(HandModelTest, SynergyMatrixMatchesCsvRight) {
  ExpectSynergyMatchesCsv(RightHand(), "Right_Hand_");
}
TEST(HandModelTest, SynergyMatrixMatchesCsvLeft) {
  ExpectSynergyMatchesCsv(LeftHand(), "Left_Hand_");
}

TEST(HandModelTest, DefaultFingertipPointsAreMeshTips) {
  // README "Fingertips": mesh extent along local +x of each distal link.
  const double extent[5] = {0.02778, 0.02246, 0.02244, 0.02243, 0.02245};
  for (int f = 0; f < 5; ++f) {
    const Fingertip& tip = RightHand().fingertips()[f];
    EXPECT_EQ(tip.name, s5fh::kFingerNames[f]);
    EXPECT_NEAR(tip.p_LT.x(), extent[f], 1e-5) << tip.name;
    EXPECT_EQ(tip.p_LT.y(), 0.0);
    EXPECT_EQ(tip.p_LT.z(), 0.0);
  }
}

TEST(HandModelTest, FingertipsAtZeroMatchReference) {
  // README "Fingertips": tip positions in base_link at q = 0, right hand (4 decimals).
  const double expected[5][3] = {{-0.1046, 0.0405, 0.1024},
                                 {-0.0250, -0.0131, 0.2065},
                                 {0.0000, -0.0131, 0.2145},
                                 {0.0223, -0.0131, 0.2075},
                                 {0.0438, -0.0131, 0.1825}};
  KinematicsData data(RightHand());
  ComputeFingertipKinematics(RightHand(), Eigen::VectorXd::Zero(9), &data);
  for (int f = 0; f < 5; ++f) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(data.p_WT(c, f), expected[f][c], 0.6e-4) << "finger " << f << " coord " << c;
    }
  }
}

TEST(HandModelTest, LeftHandIsMirrorImageOfRight) {
  std::mt19937_64 rng(7);
  KinematicsData right(RightHand()), left(LeftHand());
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd m = test::RandomMotors(RightHand(), rng);
    ComputeFingertipKinematics(RightHand(), m, &right);
    ComputeFingertipKinematics(LeftHand(), m, &left);
    Eigen::Matrix3Xd mirrored = right.p_WT;
    mirrored.row(0) *= -1;
    // Not exact: the URDFs mirror frames by flipping axes while keeping rpy angles such as
    // 1.5707 (not pi/2), which leaves differences of ~1e-5 m.
    EXPECT_LT((left.p_WT - mirrored).cwiseAbs().maxCoeff(), 5e-5) << left.p_WT << "\nvs\n"
                                                                  << mirrored;
  }
}

// ---- A small generic URDF: two fingers, a mimic chain with offsets, a prismatic joint. ----

std::string TwoFingerUrdf(
    const std::string& extra_joint_attrs = "",
    const std::string& mimic_b = "<mimic joint=\"a1\" multiplier=\"2\" offset=\"0.1\"/>",
    const std::string& mimic_c = "<mimic joint=\"b1\" multiplier=\"-0.5\" offset=\"0.2\"/>") {
  return R"(<?xml version="1.0"?>
<robot name="two">
  <link name="palm"/>
  <link name="a"/>
  <link name="b"/>
  <link name="c"/>
  <link name="d"/>
  <link name="e"/>
  <joint name="a1" type="revolute">
    <parent link="palm"/><child link="a"/>
    <origin xyz="0.01 0 0.05" rpy="0 0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="1.5" effort="1" velocity="2"/>
  </joint>
  <joint name="b1" type="revolute" )" +
         extra_joint_attrs + R"(>
    <parent link="a"/><child link="b"/>
    <origin xyz="0.04 0 0" rpy="0.1 0 0"/><axis xyz="0 1 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="2"/>
    )" + mimic_b +
         R"(
  </joint>
  <joint name="c1" type="revolute">
    <parent link="b"/><child link="c"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="2"/>
    )" + mimic_c +
         R"(
  </joint>
  <joint name="d1" type="prismatic">
    <parent link="palm"/><child link="d"/>
    <origin xyz="-0.02 0 0.05" rpy="0 0 0.3"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.02" effort="1" velocity="0.1"/>
  </joint>
  <joint name="e_fixed" type="fixed">
    <parent link="d"/><child link="e"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
  </joint>
</robot>
)";
}

HandModelOptions TwoFingerOptions() {
  HandModelOptions options;
  options.fingertips = {{"f1", "c", Eigen::Vector3d(0.02, 0, 0)},
                        {"f2", "e", Eigen::Vector3d(0, 0.01, 0.01)}};
  return options;
}

TEST(HandModelTest, GenericUrdfMimicChainComposes) {
  const HandModel model =
      HandModel::FromUrdfString(TwoFingerUrdf(), "two.urdf", TwoFingerOptions());
  ASSERT_EQ(model.num_joints(), 4);
  ASSERT_EQ(model.num_motors(), 2);  // a1 and d1, in document order
  EXPECT_EQ(model.motors()[0].name, "a1");
  EXPECT_EQ(model.motors()[1].name, "d1");
  // q_b = 2 q_a + 0.1; q_c = -0.5 q_b + 0.2 = -q_a + 0.15.
  Eigen::MatrixXd S(4, 2);
  S << 1, 0, 2, 0, -1, 0, 0, 1;
  Eigen::VectorXd q0(4);
  q0 << 0, 0.1, 0.15, 0;
  EXPECT_TRUE(model.synergy_matrix().isApprox(S));
  EXPECT_TRUE(model.synergy_offset().isApprox(q0));
  EXPECT_EQ(model.fingertip_motors(0), std::vector<int>({0}));
  EXPECT_EQ(model.fingertip_motors(1), std::vector<int>({1}));
  EXPECT_DOUBLE_EQ(model.motors()[1].velocity, 0.1);
}

TEST(HandModelTest, TightenedMotorLimitsKeepCoupledJointsInRange) {
  HandModelOptions options = TwoFingerOptions();
  options.tighten_motor_limits_to_coupled_joints = true;
  const HandModel model = HandModel::FromUrdfString(TwoFingerUrdf(), "two.urdf", options);
  // a1 in [0, 1.5]; b: -1 <= 2a + 0.1 <= 1 -> a <= 0.45; c: -1 <= -a + 0.15 <= 1 -> a <= 1.15.
  EXPECT_DOUBLE_EQ(model.motors()[0].lower, 0.0);
  EXPECT_DOUBLE_EQ(model.motors()[0].upper, 0.45);
  // On the S5FH it narrows Middle_Finger_Distal (j15) and Finger_Spread (the spreads).
  HandModelOptions s5 = s5fh::ModelOptions(s5fh::Side::kRight);
  s5.tighten_motor_limits_to_coupled_joints = true;
  const HandModel hand = HandModel::FromUrdfFile(s5fh::UrdfPath(DataDir(), s5fh::Side::kRight), s5);
  EXPECT_NEAR(hand.motors()[4].upper, 1.334 / 1.0454, 1e-9);
  EXPECT_NEAR(hand.motors()[8].upper, 0.28833 / 0.5, 1e-9);
  EXPECT_NEAR(hand.motors()[2].upper, 1.394 / 1.045, 1e-9);  // j14: 1.045 * 1.334 > 1.394
  EXPECT_NEAR(hand.motors()[3].upper, 0.79849, 1e-9);        // no mimic
}

TEST(HandModelTest, DefaultFingertipsAreLeafLinks) {
  HandModelOptions options = s5fh::ModelOptions(s5fh::Side::kRight);
  options.fingertips.clear();
  const HandModel model =
      HandModel::FromUrdfFile(s5fh::UrdfPath(DataDir(), s5fh::Side::kRight), options);
  ASSERT_EQ(model.num_fingertips(), 5);
  for (int f = 0; f < 5; ++f) {
    EXPECT_EQ(model.fingertips()[f].name, "Right_Hand_" + std::string(s5fh::kDistalLinks[f]));
    EXPECT_EQ(model.fingertips()[f].p_LT, RightHand().fingertips()[f].p_LT);
  }
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(HandModelTest, RefusesFingertipLinkWithoutMeshForDefaultPoint) {
  const std::string message =
      ErrorOf([] { HandModel::FromUrdfString(TwoFingerUrdf(), "two.urdf", HandModelOptions{}); });
  EXPECT_THAT(message, HasSubstr("two.urdf: error: fingertip 'c': link 'c' has no visual mesh"));
  EXPECT_THAT(message, HasSubstr("give the point explicitly"));
}

TEST(HandModelTest, RefusesMalformedXmlWithLine) {
  std::string xml = TwoFingerUrdf();
  xml.replace(xml.find("</robot>"), 8, "<link name=\"x\">");  // unclosed element
  const std::string message =
      ErrorOf([&] { HandModel::FromUrdfString(xml, "bad.urdf", TwoFingerOptions()); });
  EXPECT_THAT(message, HasSubstr("bad.urdf:"));
  EXPECT_THAT(message, HasSubstr(": error: malformed URDF: XML syntax error: <link> opened at "
                                 "line"));
  EXPECT_THAT(message, HasSubstr("is never closed (nor is <robot> opened at line"));
}

TEST(HandModelTest, RefusesNonRobotRoot) {
  const std::string message =
      ErrorOf([] { HandModel::FromUrdfString("<?xml version=\"1.0\"?>\n<world/>", "w.urdf", {}); });
  EXPECT_THAT(
      message,
      HasSubstr("w.urdf:2: error: malformed URDF: the root element must be <robot>, got <world>"));
}

TEST(HandModelTest, RefusesUrdfdomSchemaErrors) {
  std::string xml = TwoFingerUrdf();
  xml.replace(xml.find("<child link=\"b\"/>"), 17, "<child link=\"nowhere\"/>");
  const std::string message =
      ErrorOf([&] { HandModel::FromUrdfString(xml, "schema.urdf", TwoFingerOptions()); });
  EXPECT_THAT(message, HasSubstr("schema.urdf: error: malformed URDF (urdfdom): "));
  EXPECT_THAT(message, HasSubstr("nowhere"));
}

TEST(HandModelTest, RefusesMimicOfMissingJoint) {
  const std::string xml =
      TwoFingerUrdf("", "<mimic joint=\"ghost\" multiplier=\"1\" offset=\"0\"/>");
  const std::string message =
      ErrorOf([&] { HandModel::FromUrdfString(xml, "ghost.urdf", TwoFingerOptions()); });
  EXPECT_THAT(
      message,
      HasSubstr("ghost.urdf:18: error: joint 'b1' mimics joint 'ghost', which does not exist"));
}

TEST(HandModelTest, RefusesMimicCycle) {
  const std::string xml = TwoFingerUrdf("", "<mimic joint=\"c1\" multiplier=\"1\" offset=\"0\"/>",
                                        "<mimic joint=\"b1\" multiplier=\"1\" offset=\"0\"/>");
  const std::string message =
      ErrorOf([&] { HandModel::FromUrdfString(xml, "cycle.urdf", TwoFingerOptions()); });
  EXPECT_THAT(message, HasSubstr("cycle.urdf:14: error: mimic cycle: b1 -> c1 -> b1"));
}

TEST(HandModelTest, RefusesSelfMimic) {
  const std::string xml = TwoFingerUrdf("", "<mimic joint=\"b1\"/>");
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(xml, "self.urdf", TwoFingerOptions()); }),
              HasSubstr("error: mimic cycle: b1 -> b1"));
}

TEST(HandModelTest, RefusesMimicOfFixedJoint) {
  const std::string xml = TwoFingerUrdf("", "<mimic joint=\"e_fixed\"/>");
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(xml, "fixed.urdf", TwoFingerOptions()); }),
              HasSubstr("fixed.urdf:14: error: joint 'b1' mimics joint 'e_fixed', which is fixed"));
}

TEST(HandModelTest, RefusesUnsupportedJointType) {
  std::string xml = TwoFingerUrdf();
  xml.replace(xml.find("type=\"prismatic\""), 16, "type=\"floating\"");
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(xml, "float.urdf", TwoFingerOptions()); }),
              HasSubstr("float.urdf:26: error: joint 'd1': only revolute, continuous, prismatic "
                        "and fixed joints are supported"));
}

TEST(HandModelTest, RefusesInvertedLimits) {
  std::string xml = TwoFingerUrdf();
  xml.replace(xml.find("lower=\"0\" upper=\"1.5\""), 21, "lower=\"2\" upper=\"1.5\"");
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(xml, "lim.urdf", TwoFingerOptions()); }),
              HasSubstr("lim.urdf:9: error: joint 'a1': lower limit 2 > upper limit 1.5"));
}

TEST(HandModelTest, RefusesBadOptions) {
  HandModelOptions options = TwoFingerOptions();
  options.motor_order = {"a1", "b1"};
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(TwoFingerUrdf(), "o.urdf", options); }),
              HasSubstr("o.urdf: error: motor_order names 'b1', which is not an actuated joint; "
                        "the actuated joints are 'a1', 'd1'"));
  options.motor_order = {"a1"};
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(TwoFingerUrdf(), "o.urdf", options); }),
              HasSubstr("motor_order has 1 names but the URDF has 2 actuated joints"));
  options = TwoFingerOptions();
  options.fingertips[1].link = "nope";
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(TwoFingerUrdf(), "o.urdf", options); }),
              HasSubstr("o.urdf: error: fingertip 'f2': link 'nope' does not exist"));
  EXPECT_THAT(ErrorOf([] { HandModel::FromUrdfFile("/nonexistent/hand.urdf"); }),
              HasSubstr("/nonexistent/hand.urdf: error: cannot open URDF file"));
  EXPECT_THAT(ErrorOf([] { RightHand().FingertipIndexOrThrow("little"); }),
              HasSubstr("no fingertip named 'little'; the fingertips are 'thumb', 'index', "
                        "'middle', 'ring', 'pinky'"));
  EXPECT_THAT(ErrorOf([] { RightHand().JointPositions(Eigen::VectorXd::Zero(3)); }),
              HasSubstr("motor vector has size 3, expected 9"));
}

TEST(HandModelTest, RefusesBadMeshFile) {
  const std::string path = test::WriteTempFile("pliant_bad_mesh.stl", "this is not a mesh");
  std::string xml = TwoFingerUrdf();
  xml.replace(xml.find("<link name=\"c\"/>"), 16,
              "<link name=\"c\"><visual><geometry><mesh filename=\"" + path +
                  "\"/></geometry></visual></link>");
  HandModelOptions options = TwoFingerOptions();
  options.fingertips[0].p_LT.reset();
  EXPECT_THAT(ErrorOf([&] { HandModel::FromUrdfString(xml, "mesh.urdf", options); }),
              HasSubstr(path + ": error: not an STL file"));
}

}  // namespace
}  // namespace pliant::hand

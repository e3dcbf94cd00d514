#include "pliant/hand/internal_forces.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/QR>
#include <iostream>
#include <random>

#include "hand_test_util.h"
#include "pliant/core/error.h"

namespace pliant::hand {
namespace {

using test::RightHand;
constexpr int kThumb = 0, kIndex = 1, kMiddle = 2, kRing = 3;

// A precision-grasp-like configuration: every motor at 40 % of its range.
Eigen::VectorXd GraspMotors(const HandModel& model) {
  return model.motor_lower() + 0.4 * (model.motor_upper() - model.motor_lower());
}

TEST(InternalForcesTest, NullSpaceOfGraspMatrix) {
  const HandModel& model = RightHand();
  KinematicsData data(model);
  ComputeFingertipKinematics(model, GraspMotors(model), &data);
  const std::vector<std::vector<int>> groups = {
      {kThumb}, {kThumb, kIndex}, {kThumb, kIndex, kMiddle}, {0, 1, 2, 3, 4}};
  const int expected_null[] = {0, 1, 3, 9};  // 3k - rank G, rank G = 3, 5, 6, 6
  for (size_t g = 0; g < groups.size(); ++g) {
    const InternalForceSubspace s = ComputeInternalForceSubspace(model, data, groups[g]);
    EXPECT_EQ(s.dim_null_G, expected_null[g]);
    if (s.dim_null_G > 0) {  // (maxCoeff of an empty matrix is undefined)
      EXPECT_LT((s.G * s.N).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_TRUE((s.N.transpose() * s.N).isIdentity(1e-12));
    }
    // The controllable subspace lies in null(G): no net wrench on the object.
    if (s.dim_motor > 0) {
      EXPECT_LT((s.G * s.basis_m).cwiseAbs().maxCoeff(), 1e-12);
    }
    EXPECT_LE(s.dim_motor, s.dim_joint);
    EXPECT_LE(s.dim_joint, s.dim_null_G);
    EXPECT_TRUE(s.E_m.isApprox(s.E * model.synergy_matrix(), 1e-12) || s.E_m.isZero());
  }
}

// Independent check of the definition: springs at the contacts, the hand's tips displaced by
// J_cm dm, the free object settles at the least-squares rigid displacement du (QR here, not the
// SVD projector); the contact force change dx - G^T du must be in the reported subspace.
TEST(InternalForcesTest, SpringEquilibriumForcesLieInTheSubspace) {
  const HandModel& model = RightHand();
  KinematicsData data(model);
  std::mt19937_64 rng(5);
  const std::vector<int> fingers = {kThumb, kIndex, kMiddle};
  for (int trial = 0; trial < 10; ++trial) {
    ComputeFingertipKinematics(model, test::RandomMotors(model, rng, 0.1), &data);
    const InternalForceSubspace s = ComputeInternalForceSubspace(model, data, fingers);
    Eigen::MatrixXd J_cm(9, model.num_motors());
    for (int c = 0; c < 3; ++c) J_cm.middleRows<3>(3 * c) = data.J_hm.middleRows<3>(3 * fingers[c]);
    Eigen::MatrixXd spanned(9, 0);
    for (int probe = 0; probe < 20; ++probe) {
      const Eigen::VectorXd dm = Eigen::VectorXd::Random(model.num_motors());
      const Eigen::VectorXd dx = J_cm * dm;
      const Eigen::VectorXd du = s.G.transpose().colPivHouseholderQr().solve(dx);
      const Eigen::VectorXd f = dx - s.G.transpose() * du;
      EXPECT_LT((s.G * f).norm(), 1e-12 * (1 + dx.norm()));
      const Eigen::VectorXd outside = f - s.basis_m * (s.basis_m.transpose() * f);
      EXPECT_LT(outside.norm(), 1e-10 * (1 + f.norm()));
      spanned.conservativeResize(9, spanned.cols() + 1);
      spanned.col(spanned.cols() - 1) = f;
    }
    // ... and such forces span all of it (rank by LU, another method).
    Eigen::FullPivLU<Eigen::MatrixXd> lu(spanned);
    lu.setThreshold(1e-8);
    EXPECT_EQ(lu.rank(), s.dim_motor);
  }
}

TEST(InternalForcesTest, PaperFingerGroupDimensions) {
  const HandModel& model = RightHand();
  KinematicsData data(model);
  ComputeFingertipKinematics(model, GraspMotors(model), &data);
  struct Group {
    const char* name;
    std::vector<int> fingers;
    std::vector<int> locked;
    int null_G, joint, motor, rigid_joint, rigid_motor;
  };
  const std::vector<Group> groups = {
      {"thumb-index-middle", {kThumb, kIndex, kMiddle}, {}, 3, 3, 3, 2, 1},
      {"thumb-index-ring", {kThumb, kIndex, kRing}, {}, 3, 3, 3, 3, 0},
      {"fixed thumb + middle-ring", {kThumb, kMiddle, kRing}, {kThumb}, 3, 3, 3, 0, 0},
  };
  for (const Group& g : groups) {
    InternalForceOptions options;
    options.locked_fingers = g.locked;
    const InternalForceSubspace s = ComputeInternalForceSubspace(model, data, g.fingers, options);
    std::cout
        << g.name << ": dim null(G) = " << s.dim_null_G
        << ", controllable (20 joints) = " << s.dim_joint
        << ", controllable (9 motors, S_m) = " << s.dim_motor
        << ", rigid range∩null joints = " << s.dim_rigid_joint << ", motors = " << s.dim_rigid_motor
        << ", sigma(E) = "
        << s.singular_values.head(std::min<Eigen::Index>(3, s.singular_values.size())).transpose()
        << ", sigma(E_m) = "
        << s.singular_values_m.head(std::min<Eigen::Index>(3, s.singular_values_m.size()))
               .transpose()
        << "\n";
    EXPECT_EQ(s.dim_null_G, g.null_G) << g.name;
    EXPECT_EQ(s.dim_joint, g.joint) << g.name;
    EXPECT_EQ(s.dim_motor, g.motor) << g.name;
    EXPECT_EQ(s.dim_rigid_joint, g.rigid_joint) << g.name;
    EXPECT_EQ(s.dim_rigid_motor, g.rigid_motor) << g.name;
  }
}

TEST(InternalForcesTest, RefusesBadFingerLists) {
  const HandModel& model = RightHand();
  KinematicsData data(model);
  ComputeFingertipKinematics(model, GraspMotors(model), &data);
  auto error_of = [&](std::vector<int> fingers, std::vector<int> locked) -> std::string {
    try {
      InternalForceOptions options;
      options.locked_fingers = locked;
      ComputeInternalForceSubspace(model, data, fingers, options);
    } catch (const core::InputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_THAT(error_of({}, {}), ::testing::HasSubstr("at least one finger in contact"));
  EXPECT_THAT(error_of({0, 7}, {}), ::testing::HasSubstr("finger index 7 out of range [0, 5)"));
  EXPECT_THAT(error_of({0, 1, 0}, {}), ::testing::HasSubstr("finger 'thumb' listed twice"));
  EXPECT_THAT(error_of({1, 2}, {0}),
              ::testing::HasSubstr("locked finger 0 is not among the fingers in contact"));
}

}  // namespace
}  // namespace pliant::hand

#include "pliant/hand/kinematics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "hand_test_util.h"
#include "pliant/core/error.h"

// Counts heap allocations in the whole process, the library included. Eigen allocates with
// malloc, not operator new, so malloc itself is interposed (glibc's __libc_malloc underneath).
// Not under AddressSanitizer, which owns malloc.
#if defined(__SANITIZE_ADDRESS__)
#define PLIANT_HAND_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PLIANT_HAND_COUNT_MALLOC 0
#endif
#endif
#ifndef PLIANT_HAND_COUNT_MALLOC
#define PLIANT_HAND_COUNT_MALLOC 1
#endif

namespace {
std::atomic<long> g_allocations{0};
}  // namespace
#if PLIANT_HAND_COUNT_MALLOC
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace pliant::hand {
namespace {

using test::LeftHand;
using test::RightHand;

// An independent FK for the tests: walk the link tree with Eigen::AngleAxis from Link::X_PL.
Eigen::Isometry3d NaiveLinkPose(const HandModel& model, const Eigen::VectorXd& q, int l) {
  const Link& link = model.links()[l];
  if (link.parent_link < 0) return Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X = NaiveLinkPose(model, q, link.parent_link) * link.X_PL;
  if (link.parent_joint >= 0) {
    const Joint& joint = model.joints()[link.parent_joint];
    if (joint.type == JointType::kPrismatic) {
      X.translate(joint.axis * q(link.parent_joint));
    } else {
      X.rotate(Eigen::AngleAxisd(q(link.parent_joint), joint.axis));
    }
  }
  return X;
}

Eigen::Matrix3Xd TipsAtJoints(const HandModel& model, const Eigen::VectorXd& q) {
  KinematicsData data(model);
  data.q = q;
  ComputeForwardKinematics(model, &data);
  return data.p_WT;
}

Eigen::VectorXd RandomJoints(const HandModel& model, std::mt19937_64& rng) {
  Eigen::VectorXd q(model.num_joints());
  for (int i = 0; i < model.num_joints(); ++i) {
    q(i) = std::uniform_real_distribution<double>(model.joints()[i].lower,
                                                  model.joints()[i].upper)(rng);
  }
  return q;
}

class KinematicsTest : public ::testing::TestWithParam<int> {
 protected:
  const HandModel& model() const { return GetParam() == 0 ? RightHand() : LeftHand(); }
};

TEST_P(KinematicsTest, LinkPosesMatchIndependentTreeWalk) {
  std::mt19937_64 rng(11);
  KinematicsData data(model());
  for (int trial = 0; trial < 10; ++trial) {
    data.q = RandomJoints(model(), rng);  // joints independent: not on the synergy manifold
    ComputeForwardKinematics(model(), &data);
    ComputeLinkPoses(model(), &data);
    for (int l = 0; l < model().num_links(); ++l) {
      const Eigen::Isometry3d expected = NaiveLinkPose(model(), data.q, l);
      EXPECT_TRUE(data.X_WL[l].matrix().isApprox(expected.matrix(), 1e-12))
          << model().links()[l].name;
    }
    for (int f = 0; f < model().num_fingertips(); ++f) {
      const Fingertip& tip = model().fingertips()[f];
      EXPECT_TRUE(data.p_WT.col(f).isApprox(data.X_WL[tip.link] * tip.p_LT, 1e-12));
    }
  }
}

TEST_P(KinematicsTest, FingertipJacobianMatchesCentralDifferences) {
  std::mt19937_64 rng(12);
  KinematicsData data(model());
  const double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    data.q = RandomJoints(model(), rng);
    ComputeForwardKinematics(model(), &data);
    ComputeFingertipJacobians(model(), &data);
    Eigen::MatrixXd J_fd(3 * model().num_fingertips(), model().num_joints());
    for (int i = 0; i < model().num_joints(); ++i) {
      Eigen::VectorXd qp = data.q, qm = data.q;
      qp(i) += h;
      qm(i) -= h;
      const Eigen::Matrix3Xd d = (TipsAtJoints(model(), qp) - TipsAtJoints(model(), qm)) / (2 * h);
      J_fd.col(i) = Eigen::Map<const Eigen::VectorXd>(d.data(), d.size());
    }
    EXPECT_LT((data.J_h - J_fd).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    EXPECT_GT(data.J_h.cwiseAbs().maxCoeff(), 1e-3);  // not trivially zero
  }
}

TEST_P(KinematicsTest, SynergyJacobianMatchesMotorDifferences) {
  std::mt19937_64 rng(13);
  KinematicsData data(model()), probe(model());
  const double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd m = test::RandomMotors(model(), rng);
    ComputeFingertipKinematics(model(), m, &data);
    EXPECT_TRUE(data.J_hm.isApprox(data.J_h * model().synergy_matrix(), 1e-14));
    for (int k = 0; k < model().num_motors(); ++k) {
      Eigen::VectorXd mp = m, mm = m;
      mp(k) += h;
      mm(k) -= h;
      ComputeFingertipKinematics(model(), mp, &probe);
      const Eigen::VectorXd xp = StackedFingertipPositions(probe);
      ComputeFingertipKinematics(model(), mm, &probe);
      const Eigen::VectorXd xm = StackedFingertipPositions(probe);
      EXPECT_LT(((xp - xm) / (2 * h) - data.J_hm.col(k)).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(BothHands, KinematicsTest, ::testing::Values(0, 1),
                         [](const auto& param_info) {
                           return param_info.param == 0 ? "Right" : "Left";
                         });

TEST(KinematicsConventionTest, FlexionMovesTipsTowardsPalmSide) {
  // README frame convention: flexing a finger moves its tip towards +y; +z towards the tips.
  const HandModel& model = RightHand();
  KinematicsData open(model), closed(model);
  ComputeFingertipKinematics(model, Eigen::VectorXd::Zero(9), &open);
  for (int k : {2, 3, 4, 5, 6, 7}) {  // distal/proximal flexion channels of the four fingers
    Eigen::VectorXd m = Eigen::VectorXd::Zero(9);
    m(k) = 0.3;
    ComputeFingertipKinematics(model, m, &closed);
    bool some_tip_moved = false;
    for (int f = 1; f < 5; ++f) {
      const double dy = closed.p_WT(1, f) - open.p_WT(1, f);
      if (std::abs(dy) > 1e-6) {
        EXPECT_GT(dy, 0) << "channel " << k << " finger " << f;
        some_tip_moved = true;
      }
    }
    EXPECT_TRUE(some_tip_moved) << "channel " << k;
  }
  // Thumb opposition moves the thumb tip towards +y as well.
  Eigen::VectorXd m = Eigen::VectorXd::Zero(9);
  m(1) = 0.5;
  ComputeFingertipKinematics(model, m, &closed);
  EXPECT_GT(closed.p_WT(1, 0), open.p_WT(1, 0));
  // The opposition motor also cups the palm (j5): the ring and pinky tips move, index does not.
  EXPECT_GT((closed.p_WT.col(3) - open.p_WT.col(3)).norm(), 1e-3);
  EXPECT_LT((closed.p_WT.col(1) - open.p_WT.col(1)).norm(), 1e-15);
}

TEST(KinematicsConventionTest, FingertipMotorsFollowTheCouplings) {
  const HandModel& model = RightHand();
  // Channels: 0 TF, 1 TO, 2 ID, 3 IP, 4 MD, 5 MP, 6 R, 7 P, 8 FS.
  EXPECT_EQ(model.fingertip_motors(0), std::vector<int>({0, 1}));
  EXPECT_EQ(model.fingertip_motors(1), std::vector<int>({2, 3, 8}));
  EXPECT_EQ(model.fingertip_motors(2), std::vector<int>({4, 5}));
  EXPECT_EQ(model.fingertip_motors(3), std::vector<int>({1, 6, 8}));
  EXPECT_EQ(model.fingertip_motors(4), std::vector<int>({1, 7, 8}));
}

TEST(KinematicsHotPathTest, DoesNotAllocate) {
  if (!PLIANT_HAND_COUNT_MALLOC) GTEST_SKIP() << "malloc belongs to the sanitizer";
  const HandModel& model = RightHand();
  KinematicsData data(model);
  const Eigen::VectorXd m = Eigen::VectorXd::Constant(9, 0.3);
  ComputeFingertipKinematics(model, m, &data);
  const long before = g_allocations.load();
  for (int i = 0; i < 100; ++i) ComputeFingertipKinematics(model, m, &data);
  ComputeLinkPoses(model, &data);
  EXPECT_EQ(g_allocations.load() - before, 0);
  // The counter does see allocations made in this process.
  const Eigen::VectorXd heap = Eigen::VectorXd::Zero(1000);
  EXPECT_GT(g_allocations.load() - before, 0) << heap.size();
}

TEST(KinematicsHotPathTest, RefusesWrongSizes) {
  KinematicsData data(RightHand());
  try {
    ComputeFingertipKinematics(RightHand(), Eigen::VectorXd::Zero(20), &data);
    FAIL() << "expected InputError";
  } catch (const core::InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("motor vector has size 20, expected 9"));
  }
}

}  // namespace
}  // namespace pliant::hand

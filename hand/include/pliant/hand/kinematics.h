// Forward kinematics and fingertip Jacobians over (model, data, q), Pinocchio style.
//
// Frames: W is the URDF root link frame (`base_link` for the S5FH). Body B_i is the child
// link frame of movable joint i. Fingertip f is the point T_f fixed in its distal link.
//
//   X_WB_i = X_WB_parent(i) * X_fixed_i * motion_i(q_i),
//   motion = rotation about axis a_i by q_i (revolute) or translation a_i q_i (prismatic),
//
//   J_h (3 n_f x n_q): rows 3f..3f+2 = ∂p_WT_f/∂q, column i = a_Wi × (p_WT_f − p_WB_i)
//   (revolute) or a_Wi (prismatic) for the joints on the path to T_f, 0 elsewhere;
//   J_hm = J_h S_m (3 n_f x n_m), the synergy Jacobian of [Ficuciello 2018] eq. (CLIK).
//
// Units: metres, radians; J_h in m/rad. All buffers are sized when KinematicsData is built,
// so the Compute* functions do not allocate (checked by a test).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pliant/hand/hand_model.h"

namespace pliant::hand {

/// A rigid transform as rotation + translation (cheaper to compose than a 4x4 Isometry3d).
struct RigidTransform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

/// The mutable kinematic state for one HandModel. Build once, reuse every step.
struct KinematicsData {
  explicit KinematicsData(const HandModel& model);

  Eigen::VectorXd q;                          ///< n_q joint positions used by the last FK
  std::vector<RigidTransform> X_WB;           ///< n_q body poses
  Eigen::Matrix3Xd p_WT;                      ///< 3 x n_f fingertip positions, m
  Eigen::MatrixXd J_h;                        ///< 3 n_f x n_q, m/rad
  Eigen::MatrixXd J_hm;                       ///< 3 n_f x n_m, m/rad
  std::vector<Eigen::Isometry3d> X_WL;        ///< n_l link poses (ComputeLinkPoses)
  std::vector<RigidTransform> fixed_;         ///< model's fixed transforms in RigidTransform form
  std::vector<RigidTransform> link_in_body_;  ///< same for the link offsets
};

/// data.q = S_m m + q_0. m: n_m motor positions, rad.
void SetMotorPositions(const HandModel& model, const Eigen::Ref<const Eigen::VectorXd>& m,
                       KinematicsData* data);
/// Body poses and fingertip positions at data.q.
void ComputeForwardKinematics(const HandModel& model, KinematicsData* data);
/// J_h and J_hm at the poses of the last ComputeForwardKinematics.
void ComputeFingertipJacobians(const HandModel& model, KinematicsData* data);
/// Every link pose X_WL (for drawing meshes) at the poses of the last ComputeForwardKinematics.
void ComputeLinkPoses(const HandModel& model, KinematicsData* data);
/// The hot path: SetMotorPositions + ComputeForwardKinematics + ComputeFingertipJacobians.
void ComputeFingertipKinematics(const HandModel& model, const Eigen::Ref<const Eigen::VectorXd>& m,
                                KinematicsData* data);

/// Fingertip positions stacked as x_e (3 n_f): [p_WT_0; p_WT_1; ...].
Eigen::VectorXd StackedFingertipPositions(const KinematicsData& data);

}  // namespace pliant::hand

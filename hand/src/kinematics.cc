#include "pliant/hand/kinematics.h"

#include <cmath>

#include "pliant/core/error.h"

namespace pliant::hand {
namespace {

RigidTransform FromIsometry(const Eigen::Isometry3d& X) {
  return RigidTransform{X.linear(), X.translation()};
}

// Rotation by angle q about the unit axis a (Rodrigues), with the common unit-z case cheap.
inline Eigen::Matrix3d AxisRotation(const Eigen::Vector3d& a, double q) {
  const double c = std::cos(q), s = std::sin(q);
  Eigen::Matrix3d R;
  if (a.x() == 0 && a.y() == 0) {
    const double sz = a.z() > 0 ? s : -s;
    R << c, -sz, 0, sz, c, 0, 0, 0, 1;
    return R;
  }
  const double t = 1 - c;
  R << t * a.x() * a.x() + c, t * a.x() * a.y() - s * a.z(), t * a.x() * a.z() + s * a.y(),
      t * a.x() * a.y() + s * a.z(), t * a.y() * a.y() + c, t * a.y() * a.z() - s * a.x(),
      t * a.x() * a.z() - s * a.y(), t * a.y() * a.z() + s * a.x(), t * a.z() * a.z() + c;
  return R;
}

}  // namespace

KinematicsData::KinematicsData(const HandModel& model)
    : q(Eigen::VectorXd::Zero(model.num_joints())),
      X_WB(model.num_joints()),
      p_WT(Eigen::Matrix3Xd::Zero(3, model.num_fingertips())),
      J_h(Eigen::MatrixXd::Zero(3 * model.num_fingertips(), model.num_joints())),
      J_hm(Eigen::MatrixXd::Zero(3 * model.num_fingertips(), model.num_motors())),
      X_WL(model.num_links(), Eigen::Isometry3d::Identity()) {
  for (const Eigen::Isometry3d& X : model.joint_fixed_transform()) {
    fixed_.push_back(FromIsometry(X));
  }
  for (const Eigen::Isometry3d& X : model.link_in_body()) {
    link_in_body_.push_back(FromIsometry(X));
  }
}

void SetMotorPositions(const HandModel& model, const Eigen::Ref<const Eigen::VectorXd>& m,
                       KinematicsData* data) {
  PLIANT_CHECK_INPUT(m.size() == model.num_motors(), core::SourceLocation{},
                     "SetMotorPositions: motor vector has size ", m.size(), ", expected ",
                     model.num_motors(), " (one per motor of '", model.name(), "')");
  data->q = model.synergy_offset();
  for (const HandModel::SynergyEntry& e : model.synergy_entries()) {
    data->q(e.joint) += e.coefficient * m(e.motor);
  }
}

void ComputeForwardKinematics(const HandModel& model, KinematicsData* data) {
  PLIANT_CHECK_INPUT(data->q.size() == model.num_joints(), core::SourceLocation{},
                     "ComputeForwardKinematics: data.q has size ", data->q.size(), ", expected ",
                     model.num_joints(), "; build KinematicsData from this model");
  const std::vector<Joint>& joints = model.joints();
  const std::vector<int>& parent = model.joint_parent();
  for (int i : model.topological_order()) {
    const Joint& joint = joints[i];
    const RigidTransform& F = data->fixed_[i];
    RigidTransform& X = data->X_WB[i];
    // X_W(before motion) = X_W,parent * F.
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    if (parent[i] >= 0) {
      const RigidTransform& P = data->X_WB[parent[i]];
      R.noalias() = P.R * F.R;
      p.noalias() = P.R * F.p;
      p += P.p;
    } else {
      R = F.R;
      p = F.p;
    }
    const double qi = data->q(i);
    if (joint.type == JointType::kPrismatic) {
      X.R = R;
      X.p.noalias() = R * joint.axis;
      X.p = X.p * qi + p;
    } else {
      X.R.noalias() = R * AxisRotation(joint.axis, qi);
      X.p = p;
    }
  }
  const std::vector<int>& tip_body = model.fingertip_body();
  const std::vector<Eigen::Vector3d>& tip_in_body = model.fingertip_in_body();
  for (int f = 0; f < model.num_fingertips(); ++f) {
    const int b = tip_body[f];
    if (b < 0) {
      data->p_WT.col(f) = tip_in_body[f];
    } else {
      data->p_WT.col(f).noalias() = data->X_WB[b].R * tip_in_body[f];
      data->p_WT.col(f) += data->X_WB[b].p;
    }
  }
}

void ComputeFingertipJacobians(const HandModel& model, KinematicsData* data) {
  const std::vector<Joint>& joints = model.joints();
  for (int f = 0; f < model.num_fingertips(); ++f) {
    const Eigen::Vector3d p = data->p_WT.col(f);
    for (int i : model.fingertip_support(f)) {
      const RigidTransform& X = data->X_WB[i];
      const Eigen::Vector3d a = X.R * joints[i].axis;  // the motion leaves the axis fixed
      if (joints[i].type == JointType::kPrismatic) {
        data->J_h.block<3, 1>(3 * f, i) = a;
      } else {
        data->J_h.block<3, 1>(3 * f, i) = a.cross(p - X.p);
      }
    }
  }
  data->J_hm.setZero();
  for (const HandModel::SynergyEntry& e : model.synergy_entries()) {
    data->J_hm.col(e.motor) += e.coefficient * data->J_h.col(e.joint);
  }
}

void ComputeLinkPoses(const HandModel& model, KinematicsData* data) {
  const std::vector<int>& body = model.link_body();
  for (int l = 0; l < model.num_links(); ++l) {
    const RigidTransform& L = data->link_in_body_[l];
    Eigen::Isometry3d& X = data->X_WL[l];
    if (body[l] < 0) {
      X.linear() = L.R;
      X.translation() = L.p;
    } else {
      const RigidTransform& B = data->X_WB[body[l]];
      X.linear() = B.R * L.R;
      X.translation() = B.R * L.p + B.p;
    }
  }
}

void ComputeFingertipKinematics(const HandModel& model, const Eigen::Ref<const Eigen::VectorXd>& m,
                                KinematicsData* data) {
  SetMotorPositions(model, m, data);
  ComputeForwardKinematics(model, data);
  ComputeFingertipJacobians(model, data);
}

Eigen::VectorXd StackedFingertipPositions(const KinematicsData& data) {
  return Eigen::Map<const Eigen::VectorXd>(data.p_WT.data(), data.p_WT.size());
}

}  // namespace pliant::hand

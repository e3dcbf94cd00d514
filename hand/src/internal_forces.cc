#include "pliant/hand/internal_forces.h"

#include <Eigen/SVD>
#include <algorithm>

#include "pliant/core/error.h"

namespace pliant::hand {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// Orthonormal basis of range(A), singular values, with rank threshold `absolute_tolerance`.
struct Range {
  Eigen::MatrixXd basis;
  Eigen::VectorXd singular_values;
};

Range RangeOf(const Eigen::MatrixXd& A, double absolute_tolerance) {
  Range out;
  if (A.cols() == 0) {
    out.basis.resize(A.rows(), 0);
    return out;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullU);
  out.singular_values = svd.singularValues();
  int rank = 0;
  while (rank < out.singular_values.size() && out.singular_values(rank) > absolute_tolerance) {
    ++rank;
  }
  out.basis = svd.matrixU().leftCols(rank);
  return out;
}

// dim(range(A) ∩ span(N)) for orthonormal bases A and N of the same ambient space.
int IntersectionDimension(const Eigen::MatrixXd& A, const Eigen::MatrixXd& N) {
  if (A.cols() == 0 || N.cols() == 0) return 0;
  Eigen::MatrixXd both(A.rows(), A.cols() + N.cols());
  both << A, N;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(both);
  const int rank_sum = static_cast<int>((svd.singularValues().array() > 1e-8).count());
  return static_cast<int>(A.cols() + N.cols()) - rank_sum;
}

}  // namespace

Eigen::MatrixXd GraspMatrix(const Eigen::Matrix3Xd& p_WC, const Eigen::Vector3d& p_WO) {
  Eigen::MatrixXd G(6, 3 * p_WC.cols());
  for (Eigen::Index c = 0; c < p_WC.cols(); ++c) {
    G.block<3, 3>(0, 3 * c).setIdentity();
    G.block<3, 3>(3, 3 * c) = Skew(p_WC.col(c) - p_WO);
  }
  return G;
}

InternalForceSubspace ComputeInternalForceSubspace(const HandModel& model,
                                                   const KinematicsData& data,
                                                   std::span<const int> fingers,
                                                   const InternalForceOptions& options) {
  const core::SourceLocation here{};
  PLIANT_CHECK_INPUT(!fingers.empty(), here, "internal forces need at least one finger in contact");
  for (size_t a = 0; a < fingers.size(); ++a) {
    PLIANT_CHECK_INPUT(fingers[a] >= 0 && fingers[a] < model.num_fingertips(), here,
                       "finger index ", fingers[a], " out of range [0, ", model.num_fingertips(),
                       ")");
    for (size_t b = 0; b < a; ++b) {
      PLIANT_CHECK_INPUT(fingers[a] != fingers[b], here, "finger '",
                         model.fingertips()[fingers[a]].name, "' listed twice");
    }
  }
  for (int f : options.locked_fingers) {
    PLIANT_CHECK_INPUT(std::find(fingers.begin(), fingers.end(), f) != fingers.end(), here,
                       "locked finger ", f, " is not among the fingers in contact");
  }
  PLIANT_CHECK_INPUT(options.relative_tolerance > 0 && options.relative_tolerance < 1, here,
                     "relative_tolerance = ", options.relative_tolerance, " must be in (0, 1)");

  const int k = static_cast<int>(fingers.size());
  const int nq = model.num_joints(), nm = model.num_motors();
  InternalForceSubspace out;
  out.fingers.assign(fingers.begin(), fingers.end());

  Eigen::Matrix3Xd p_WC(3, k);
  Eigen::MatrixXd J_c(3 * k, nq), J_cm(3 * k, nm);
  for (int c = 0; c < k; ++c) {
    p_WC.col(c) = data.p_WT.col(fingers[c]);
    J_c.middleRows<3>(3 * c) = data.J_h.middleRows<3>(3 * fingers[c]);
  }
  // Locked fingers: their joints and the motors driving them stay still.
  std::vector<bool> joint_locked(nq, false), motor_locked(nm, false);
  for (int f : options.locked_fingers) {
    for (int j : model.fingertip_support(f)) joint_locked[j] = true;
    for (int m : model.fingertip_motors(f)) motor_locked[m] = true;
  }
  for (int j = 0; j < nq; ++j) {
    if (joint_locked[j]) J_c.col(j).setZero();
  }
  // An unlocked motor drives no locked joint (it would be in fingertip_motors of the locked
  // finger), so J_cm = J_c S_m with the locked motor columns zeroed: a locked motor stays still
  // even where it drives joints outside the locked finger (the S5FH thumb motor's j5).
  J_cm = J_c * model.synergy_matrix();
  for (int m = 0; m < nm; ++m) {
    if (motor_locked[m]) J_cm.col(m).setZero();
  }

  out.p_WO = p_WC.rowwise().mean();
  out.G = GraspMatrix(p_WC, out.p_WO);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_G(out.G, Eigen::ComputeFullV);
  const double g_tol = options.relative_tolerance * svd_G.singularValues()(0);
  const int rank_G = static_cast<int>((svd_G.singularValues().array() > g_tol).count());
  out.dim_null_G = 3 * k - rank_G;
  out.N = svd_G.matrixV().rightCols(out.dim_null_G);
  const Eigen::MatrixXd P_N = out.N * out.N.transpose();

  const double j_scale = std::max(J_c.norm(), J_cm.norm());
  const double tol = options.relative_tolerance * std::max(j_scale, 1e-12);
  out.E = P_N * J_c;
  out.E_m = P_N * J_cm;  // = E S_m, locked motor columns zeroed
  const Range range = RangeOf(out.E, tol);
  const Range range_m = RangeOf(out.E_m, tol);
  out.basis = range.basis;
  out.basis_m = range_m.basis;
  out.singular_values = range.singular_values;
  out.singular_values_m = range_m.singular_values;
  out.dim_joint = static_cast<int>(out.basis.cols());
  out.dim_motor = static_cast<int>(out.basis_m.cols());
  out.dim_rigid_joint = IntersectionDimension(RangeOf(J_c, tol).basis, out.N);
  out.dim_rigid_motor = IntersectionDimension(RangeOf(J_cm, tol).basis, out.N);
  return out;
}

}  // namespace pliant::hand

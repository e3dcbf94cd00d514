// The subspace of internal contact forces that the hand can control, with and without the
// mechanical synergies (how much underactuation costs, as a number).
//
// Contacts: point contacts with friction at the fingertips T_1..T_k of the fingers in contact;
// contact forces f = [f_1; ...; f_k] ∈ R^{3k} (world axes, newtons) applied by the hand to the
// object. Grasp matrix (object reference point o = centroid of the contacts, world axes):
//
//     G = [ I_3 ... I_3 ; [p_1 - o]x ... [p_k - o]x ]  (6 x 3k),   w = G f  (object wrench).
//
// Internal forces are the null space of G (dimension 3k - rank G: 3 for three non-collinear
// contacts, 1 for two). Which of them the hand can produce follows the synergy grasp analysis of
// [Prattichizzo, Malvezzi, Gabiccini, Bicchi 2013, "On motion and force controllability of
// precision grasps with hands actuated by soft synergies", IEEE T-RO 29(6)], eq. for E:
//
//     E = (I - G_K^R G) K_c J S,     G_K^R = K_c G^T (G K_c G^T)^-1,
//
// the forces reached by changing the actuation references after the object has moved to its new
// equilibrium. We take equal isotropic contact stiffness K_c = k_c I and rigid joints and motors;
// then G_K^R G = G^+ G and, since k_c only scales, the subspace is
//
//     E   = P_N J_c      (3k x n_q, fully actuated: every joint its own motor),
//     E_m = E S_m = P_N J_c S_m = P_N J_cm   (3k x n_m, the synergy-driven hand),
//
// with P_N = I - G^+ G the orthogonal projector on null(G) and J_c the rows of J_h of the
// fingers in contact. The controllable internal forces are range(E_m) ⊆ null(G); their dimension
// rank(E_m) <= rank(E) <= dim null(G). Columns of locked joints / motors (a "fixed" finger) are
// zeroed first. For comparison we also report the stricter rigid-body notion
// dim(range(J_c [S_m]) ∩ null(G)) (forces reachable by joint motions that do not move the object).
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "pliant/hand/hand_model.h"
#include "pliant/hand/kinematics.h"

namespace pliant::hand {

struct InternalForceOptions {
  /// Fingers in contact whose joints and motors do not move (the paper's "fixed thumb"). A
  /// locked finger locks every joint on its path from the root and every motor driving one of
  /// them (on the S5FH locking the thumb also locks the palm joint j5 through Thumb_Opposition).
  std::vector<int> locked_fingers;
  /// Singular values below relative_tolerance * (largest singular value of J_c) count as zero.
  double relative_tolerance = 1e-8;
};

struct InternalForceSubspace {
  std::vector<int> fingers;           ///< fingertip indices in contact, in the order of the rows
  Eigen::Vector3d p_WO;               ///< object reference point (contact centroid), m
  Eigen::MatrixXd G;                  ///< 6 x 3k grasp matrix
  Eigen::MatrixXd N;                  ///< 3k x dim_null_G, orthonormal basis of null(G)
  Eigen::MatrixXd E;                  ///< 3k x n_q, P_N J_c (locked joint columns zero)
  Eigen::MatrixXd E_m;                ///< 3k x n_m, E S_m with the locked motor columns zeroed
  Eigen::MatrixXd basis;              ///< 3k x dim_joint, orthonormal basis of range(E)
  Eigen::MatrixXd basis_m;            ///< 3k x dim_motor, orthonormal basis of range(E_m)
  Eigen::VectorXd singular_values;    ///< of E, descending, N/rad-free (m/rad)
  Eigen::VectorXd singular_values_m;  ///< of E_m, descending
  int dim_null_G = 0;
  int dim_joint = 0;        ///< controllable internal forces, fully actuated
  int dim_motor = 0;        ///< controllable internal forces with the synergies S_m
  int dim_rigid_joint = 0;  ///< dim(range(J_c) ∩ null(G))
  int dim_rigid_motor = 0;  ///< dim(range(J_c S_m) ∩ null(G))
};

/// Computes the subspace at the configuration of the last ComputeFingertipKinematics in `data`.
/// Throws InputError for an empty, repeated or out-of-range finger list, or a locked finger that
/// is not in contact.
InternalForceSubspace ComputeInternalForceSubspace(const HandModel& model,
                                                   const KinematicsData& data,
                                                   std::span<const int> fingers,
                                                   const InternalForceOptions& options = {});

/// The 6 x 3k grasp matrix of point contacts at the columns of `p_WC` (3 x k) about `p_WO`.
Eigen::MatrixXd GraspMatrix(const Eigen::Matrix3Xd& p_WC, const Eigen::Vector3d& p_WO);

}  // namespace pliant::hand

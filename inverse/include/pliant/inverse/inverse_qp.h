// The QP of the inverse problem [Ficuciello et al. 2018, Sec. III; Coevoet et al. 2017]:
// with the linear model of compliance.h, delta_e = W_ea lambda + delta_e^free - p_des and
// delta_a = W_aa lambda + delta_a^free - h_a(x_rest) (the finger stroke along its direction),
//
//   minimise over lambda   1/2 sum_i q_i (W_ea lambda + e_free)_i^2 + epsilon/2 lambda^T W_aa lambda
//   subject to             max(f_min, lambda_prev - df) <= lambda <= min(f_max, lambda_prev + df)
//                          max(d_min, d_prev - dd)  <= W_aa lambda + a_free <= min(d_max, d_prev + dd)
//
// e_free = delta_e^free - p_des (m), q_i >= 0 the per-axis weights, epsilon >= 0 the weight of
// the actuation energy 1/2 lambda^T W_aa lambda (J), which picks the least-effort solution when
// the effectors do not determine lambda; df, dd the optional per-step variation limits
// (+inf: none). As a QP: H = W_ea^T Q W_ea + epsilon W_aa, g = W_ea^T Q e_free.
// An unreachable target gives the closest reachable deformation (the constrained least-squares
// optimum); a reachable one (epsilon = 0) is met exactly by the linear model.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "pliant/inverse/compliance.h"
#include "pliant/inverse/qp.h"

namespace pliant::inverse {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

struct ActuatorLimits {
  double min_force = -kInf;         ///< N
  double max_force = kInf;          ///< N
  double min_displacement = -kInf;  ///< m, stroke along the direction from the rest point
  double max_displacement = kInf;   ///< m
  double max_force_step = kInf;     ///< N per QP step (|lambda - lambda_prev| <=)
  double max_displacement_step = kInf;  ///< m per QP step
};

struct InverseQpInput {
  const ComplianceBlocks* blocks = nullptr;
  Eigen::VectorXd targets;       ///< ne, p_des per effector row (m)
  Eigen::VectorXd weights;       ///< ne, q_i >= 0
  Eigen::VectorXd actuator_rest; ///< na, h_a(x_rest) (m): the stroke origin
  std::vector<ActuatorLimits> limits;  ///< na
  Eigen::VectorXd lambda_prev;   ///< na (N), for the force variation limit
  Eigen::VectorXd stroke_prev;   ///< na (m), for the displacement variation limit
  double epsilon = 0;            ///< weight of the actuation energy
};

/// The QpProblem above. Bounds that cross (lambda_prev outside [f_min, f_max] by more than df)
/// are collapsed onto the nearest admissible force, so the problem stays well-formed.
QpProblem BuildInverseQp(const InverseQpInput& input);

/// Scratch of the in-place BuildInverseQp, kept by the caller between calls.
struct InverseQpWorkspace {
  Eigen::MatrixXd weighted_w_ea;  ///< ne x na, Q W_ea
  Eigen::VectorXd effector_error; ///< ne, delta_e^free - p_des (m)
};
/// The same problem (bitwise), written into `problem` reusing its storage and `workspace`: no
/// heap allocation once na and ne have been seen (the QP loop's steady state).
void BuildInverseQp(const InverseQpInput& input, QpProblem* problem,
                    InverseQpWorkspace* workspace);

/// The linear model's prediction for lambda.
struct InversePrediction {
  Eigen::VectorXd effectors;  ///< ne, W_ea lambda + delta_e^free (m)
  Eigen::VectorXd strokes;    ///< na, W_aa lambda + delta_a^free - h_a(x_rest) (m)
  double residual = 0;        ///< sqrt(sum q_i (effectors - targets)_i^2) (m)
};
InversePrediction Predict(const InverseQpInput& input, const Eigen::VectorXd& lambda);
/// The same (bitwise) into `out`, reusing its storage: no allocation once sized.
void Predict(const InverseQpInput& input, const Eigen::VectorXd& lambda, InversePrediction* out);

}  // namespace pliant::inverse

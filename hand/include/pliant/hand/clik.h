// Closed-loop inverse kinematics in motor space, the scheme of [Ficuciello 2018] Sec. IV:
//
//     m_dot = K J_hm(m)^T (x_d - x_e(m))                        (kTranspose, the paper's)
//     m_dot = K J_hm^T (J_hm J_hm^T + λ² I)^-1 (x_d - x_e)      (kDampedLeastSquares)
//
// integrated with explicit Euler at `rate` Hz from the measured motor positions m (feedback):
//
//     m_next = clamp(m + dt s m_dot, lower, upper),   dt = 1 / rate,
//     s = min(1, min_k v_max,k / |m_dot,k|)   (velocity limit by uniform scaling, keeps direction)
//
// Only the rows of the fingers in contact (`fingers`) enter x_d - x_e; motors that move none of
// them get m_dot = 0, so the other fingers hold. The transpose scheme is projected gradient
// descent on ½ Σ_f |x_d,f − x_e,f|² within the motor box, so an unreachable target ends at the
// least-error configuration within limits (a local minimum).
//
// Units: x in metres, m in radians, K in rad²/(m²·s) for kTranspose and 1/s for
// kDampedLeastSquares, λ in m/rad (the units of J_hm).
// Error terms as in the paper: per-finger |x_d,f − x_e,f| and the centroid error
// |mean_f x_d,f − mean_f x_e,f| over the controlled fingers.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

#include "pliant/hand/hand_model.h"
#include "pliant/hand/kinematics.h"

namespace pliant::hand {

enum class ClikMethod { kTranspose, kDampedLeastSquares };

struct ClikOptions {
  ClikMethod method = ClikMethod::kTranspose;
  double rate = 1000;        ///< Hz, integration (and control) rate, > 0
  double gain = 2.0e4;       ///< K: rad²/(m²·s) (kTranspose) or 1/s (kDampedLeastSquares), > 0
  double damping = 0.01;     ///< λ, m/rad, > 0 for kDampedLeastSquares
  std::vector<int> fingers;  ///< controlled fingertips (the fingers in contact), non-empty
  /// Per-motor limits; empty means the model's (URDF) values. Velocity in rad/s, > 0.
  Eigen::VectorXd lower, upper, velocity_limit;
};

/// Residual of the controlled fingers, metres.
struct ClikErrors {
  Eigen::VectorXd per_finger;  ///< |x_d,f − x_e,f| in the order of ClikOptions::fingers
  double centroid = 0;         ///< |mean x_d − mean x_e|
  double max = 0;              ///< max of per_finger
};

struct ClikSolveResult {
  Eigen::VectorXd m;  ///< final motor positions, rad
  int iterations = 0;
  bool converged = false;  ///< max per-finger error below the tolerance
  ClikErrors errors;       ///< at m
};

class ClikController {
 public:
  /// Validates the options against the model (throws InputError naming the bad field).
  /// Keeps a reference to `model`, which must outlive the controller.
  ClikController(const HandModel& model, ClikOptions options);

  /// One control step from measured motors m (n_m) towards targets x_d (3 x n_f; only the
  /// controlled columns are read, they must be finite). Writes the next motor command to
  /// m_next (n_m) and updates errors() at m. No allocation.
  void Step(const Eigen::Ref<const Eigen::VectorXd>& m,
            const Eigen::Ref<const Eigen::Matrix3Xd>& x_d, Eigen::Ref<Eigen::VectorXd> m_next);
  /// The same with the kinematics (the feedback) at the measured motors and the integration
  /// from the previous command: m_next = clamp(m_command + dt m_dot(m_measured)). Use this with
  /// a driver whose motors lag their commands (HandDriver).
  void Step(const Eigen::Ref<const Eigen::VectorXd>& m_measured,
            const Eigen::Ref<const Eigen::VectorXd>& m_command,
            const Eigen::Ref<const Eigen::Matrix3Xd>& x_d, Eigen::Ref<Eigen::VectorXd> m_next);

  /// Steps from m0 (the command fed back as the measurement) until the max per-finger error is
  /// below `tolerance` (m), the motors stop moving (|Δm| < 1e-12 rad), or max_iterations.
  ClikSolveResult Solve(const Eigen::Ref<const Eigen::VectorXd>& m0,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& x_d, int max_iterations,
                        double tolerance = 1e-4);

  /// Error terms of the last Step (at its input m).
  const ClikErrors& errors() const { return errors_; }
  /// m_dot of the last Step after the velocity scaling, rad/s.
  const Eigen::VectorXd& motor_velocity() const { return m_dot_; }
  const ClikOptions& options() const { return options_; }
  const KinematicsData& kinematics() const { return data_; }

  /// The error terms of `p_WT` (3 x n_f) against x_d for the controlled fingers.
  ClikErrors Errors(const Eigen::Matrix3Xd& p_WT, const Eigen::Matrix3Xd& x_d) const;

 private:
  const HandModel& model_;
  ClikOptions options_;
  KinematicsData data_;
  std::vector<bool> controlled_;
  Eigen::VectorXd e_;  // 3 n_f stacked error, zero on uncontrolled rows
  Eigen::MatrixXd J_;  // J_hm with uncontrolled rows zeroed
  Eigen::MatrixXd JJt_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
  Eigen::VectorXd y_;
  Eigen::VectorXd m_dot_;
  ClikErrors errors_;
};

}  // namespace pliant::hand

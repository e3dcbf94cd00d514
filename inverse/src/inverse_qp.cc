#include "pliant/inverse/inverse_qp.h"

#include <algorithm>
#include <cmath>

#include "pliant/core/error.h"

namespace pliant::inverse {

QpProblem BuildInverseQp(const InverseQpInput& in) {
  const ComplianceBlocks& b = *in.blocks;
  const Eigen::Index na = b.w_aa.rows();
  const Eigen::Index ne = b.w_ea.rows();
  PLIANT_ASSERT(in.targets.size() == ne && in.weights.size() == ne);
  PLIANT_ASSERT(static_cast<Eigen::Index>(in.limits.size()) == na && in.actuator_rest.size() == na);
  const Eigen::VectorXd e_free = b.effector_free - in.targets;
  QpProblem p;
  const Eigen::MatrixXd qw = in.weights.asDiagonal() * b.w_ea;
  p.hessian = b.w_ea.transpose() * qw + in.epsilon * b.w_aa;
  p.hessian = 0.5 * (p.hessian + p.hessian.transpose()).eval();  // exact symmetry
  p.gradient = qw.transpose() * e_free;
  p.lower.resize(na);
  p.upper.resize(na);
  p.rows = b.w_aa;
  p.row_lower.resize(na);
  p.row_upper.resize(na);
  const bool have_prev = in.lambda_prev.size() == na;
  const bool have_stroke = in.stroke_prev.size() == na;
  for (Eigen::Index i = 0; i < na; ++i) {
    const ActuatorLimits& l = in.limits[i];
    double lo = l.min_force, hi = l.max_force;
    if (have_prev && std::isfinite(l.max_force_step)) {
      lo = std::max(lo, in.lambda_prev[i] - l.max_force_step);
      hi = std::min(hi, in.lambda_prev[i] + l.max_force_step);
      if (lo > hi) {  // lambda_prev outside [min, max] by more than a step: go to the nearer end
        const double nearest = std::clamp(in.lambda_prev[i], l.min_force, l.max_force);
        lo = hi = nearest;
      }
    }
    p.lower[i] = lo;
    p.upper[i] = hi;
    // Stroke rows: d_min <= W_aa lambda + a_free - a_rest <= d_max.
    const double offset = b.actuator_free[i] - in.actuator_rest[i];
    double dlo = l.min_displacement, dhi = l.max_displacement;
    if (have_stroke && std::isfinite(l.max_displacement_step)) {
      dlo = std::max(dlo, in.stroke_prev[i] - l.max_displacement_step);
      dhi = std::min(dhi, in.stroke_prev[i] + l.max_displacement_step);
      if (dlo > dhi) {
        const double nearest = std::clamp(in.stroke_prev[i], l.min_displacement,
                                          l.max_displacement);
        dlo = dhi = nearest;
      }
    }
    p.row_lower[i] = dlo - offset;
    p.row_upper[i] = dhi - offset;
  }
  return p;
}

InversePrediction Predict(const InverseQpInput& in, const Eigen::VectorXd& lambda) {
  const ComplianceBlocks& b = *in.blocks;
  InversePrediction out;
  out.effectors = b.w_ea * lambda + b.effector_free;
  out.strokes = b.w_aa * lambda + b.actuator_free - in.actuator_rest;
  out.residual = std::sqrt(
      (in.weights.array() * (out.effectors - in.targets).array().square()).sum());
  return out;
}

}  // namespace pliant::inverse

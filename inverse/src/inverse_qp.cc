#include "pliant/inverse/inverse_qp.h"

#include <algorithm>
#include <cmath>

#include "pliant/core/error.h"

namespace pliant::inverse {

QpProblem BuildInverseQp(const InverseQpInput& in) {
  QpProblem p;
  InverseQpWorkspace workspace;
  BuildInverseQp(in, &p, &workspace);
  return p;
}

void BuildInverseQp(const InverseQpInput& in, QpProblem* out, InverseQpWorkspace* ws) {
  const ComplianceBlocks& b = *in.blocks;
  const Eigen::Index na = b.w_aa.rows();
  const Eigen::Index ne = b.w_ea.rows();
  PLIANT_ASSERT(in.targets.size() == ne && in.weights.size() == ne);
  PLIANT_ASSERT(static_cast<Eigen::Index>(in.limits.size()) == na && in.actuator_rest.size() == na);
  QpProblem& p = *out;
  // Every product goes into storage of the right size (noalias), in the order of evaluation
  // Eigen used for the former by-value expressions, so the numbers are bitwise the same.
  ws->effector_error = b.effector_free - in.targets;
  ws->weighted_w_ea.noalias() = in.weights.asDiagonal() * b.w_ea;
  p.hessian.noalias() = in.epsilon * b.w_aa;
  p.hessian.noalias() += b.w_ea.transpose() * ws->weighted_w_ea;
  for (Eigen::Index j = 0; j < na; ++j) {  // exact symmetry: 0.5 (H + H^T)
    for (Eigen::Index i = j + 1; i < na; ++i) {
      const double v = 0.5 * (p.hessian(i, j) + p.hessian(j, i));
      p.hessian(i, j) = v;
      p.hessian(j, i) = v;
    }
  }
  p.gradient.noalias() = ws->weighted_w_ea.transpose() * ws->effector_error;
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
}


InversePrediction Predict(const InverseQpInput& in, const Eigen::VectorXd& lambda) {
  InversePrediction out;
  Predict(in, lambda, &out);
  return out;
}

void Predict(const InverseQpInput& in, const Eigen::VectorXd& lambda, InversePrediction* out) {
  const ComplianceBlocks& b = *in.blocks;
  // As the expressions W_ea lambda + e_free and (W_aa lambda + a_free) - a_rest, in place.
  out->effectors = b.effector_free;
  out->effectors.noalias() += b.w_ea * lambda;
  out->strokes.noalias() = b.w_aa * lambda;
  out->strokes += b.actuator_free;
  out->strokes -= in.actuator_rest;
  out->residual = std::sqrt(
      (in.weights.array() * (out->effectors - in.targets).array().square()).sum());
}

}  // namespace pliant::inverse

#include "pliant/inverse/contact_pgs.h"

#include <algorithm>
#include <cmath>

#include "pliant/core/error.h"

namespace pliant::inverse {

double ComplementarityResidual(const Eigen::VectorXd& lambda, const Eigen::VectorXd& delta,
                               const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  double worst = 0;
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    double v;
    if (lambda[i] <= lo[i] && lambda[i] >= hi[i]) {
      v = 0;  // lo == hi: the force is prescribed
    } else if (lambda[i] <= lo[i]) {
      v = std::max(0.0, -delta[i]);
    } else if (lambda[i] >= hi[i]) {
      v = std::max(0.0, delta[i]);
    } else {
      v = std::abs(delta[i]);
    }
    worst = std::max(worst, v);
  }
  return worst;
}

PgsResult SolveContactPgs(const Eigen::MatrixXd& w, const Eigen::VectorXd& delta_free,
                          const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                          const Eigen::VectorXd& lambda0, const PgsOptions& options) {
  const Eigen::Index n = delta_free.size();
  PLIANT_ASSERT(w.rows() == n && w.cols() == n && lo.size() == n && hi.size() == n);
  PgsResult r;
  r.lambda = lambda0.size() == n ? lambda0 : Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    r.lambda[i] = std::clamp(r.lambda[i], lo[i], std::max(lo[i], hi[i]));
    if (!(w(i, i) > 0)) ++r.degenerate_rows;
  }
  r.delta = w * r.lambda + delta_free;
  const double scale = std::max(delta_free.lpNorm<Eigen::Infinity>(), 1e-300);
  r.residual = ComplementarityResidual(r.lambda, r.delta, lo, hi);
  for (int it = 0; it < options.max_iterations && r.residual > options.tolerance * scale; ++it) {
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!(w(i, i) > 0)) continue;
      const double delta_i = w.row(i).dot(r.lambda) + delta_free[i];
      const double updated = std::clamp(r.lambda[i] - delta_i / w(i, i), lo[i], hi[i]);
      r.lambda[i] = updated;
    }
    r.iterations = it + 1;
    r.delta = w * r.lambda + delta_free;
    r.residual = ComplementarityResidual(r.lambda, r.delta, lo, hi);
  }
  r.converged = r.residual <= options.tolerance * scale;
  return r;
}

}  // namespace pliant::inverse

#include "pliant/inverse/contact_pgs.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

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

PgsResult SolveUnilateralLcp(const Eigen::MatrixXd& w, const Eigen::VectorXd& delta_free,
                             const std::vector<char>& pushing0, double tolerance) {
  const Eigen::Index n = delta_free.size();
  PLIANT_ASSERT(w.rows() == n && w.cols() == n);
  PgsResult r;
  r.lambda = Eigen::VectorXd::Zero(n);
  r.delta = delta_free;
  std::vector<char> in_f(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i)
    in_f[static_cast<std::size_t>(i)] = static_cast<Eigen::Index>(pushing0.size()) == n
                                            ? pushing0[static_cast<std::size_t>(i)] != 0
                                            : delta_free[i] < 0;
  const double scale = std::max(delta_free.lpNorm<Eigen::Infinity>(), 1e-300);
  const double tol = tolerance * scale;
  const Eigen::VectorXd lo = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd hi = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  const int cap = static_cast<int>(10 * n + 10);
  Eigen::Index best_count = n + 1;
  int tries = 3;
  std::vector<Eigen::Index> f;
  for (int it = 0; it <= cap; ++it) {
    f.clear();
    for (Eigen::Index i = 0; i < n; ++i)
      if (in_f[static_cast<std::size_t>(i)]) f.push_back(i);
    const auto nf = static_cast<Eigen::Index>(f.size());
    r.lambda.setZero();
    if (nf > 0) {
      Eigen::MatrixXd wff(nf, nf);
      Eigen::VectorXd qf(nf);
      for (Eigen::Index a = 0; a < nf; ++a) {
        for (Eigen::Index b = 0; b < nf; ++b) wff(a, b) = w(f[a], f[b]);
        qf[a] = -delta_free[f[a]];
      }
      const Eigen::LLT<Eigen::MatrixXd> llt(wff);
      if (llt.info() != Eigen::Success) {
        ++r.degenerate_rows;
        break;
      }
      const Eigen::VectorXd lf = llt.solve(qf);
      for (Eigen::Index a = 0; a < nf; ++a) r.lambda[f[a]] = lf[a];
    }
    r.delta = w * r.lambda + delta_free;
    r.iterations = it;
    // Rows on the wrong side: a pulling force, or a penetration without a force.
    Eigen::Index count = 0, last = -1;
    for (Eigen::Index i = 0; i < n; ++i) {
      const bool wrong = in_f[static_cast<std::size_t>(i)] ? r.lambda[i] < -tol : r.delta[i] < -tol;
      if (wrong) {
        ++count;
        last = i;
      }
    }
    if (count == 0) {
      r.lambda = r.lambda.cwiseMax(0.0);
      r.delta = w * r.lambda + delta_free;
      r.residual = ComplementarityResidual(r.lambda, r.delta, lo, hi);
      r.converged = r.residual <= std::max(tol, 1e3 * std::numeric_limits<double>::epsilon() *
                                                    scale);
      return r;
    }
    bool flip_all;
    if (count < best_count) {  // progress: flip every wrong row
      best_count = count;
      tries = 3;
      flip_all = true;
    } else if (tries > 0) {  // no progress: a few more block flips
      --tries;
      flip_all = true;
    } else {  // Murty's rule: the wrong row of largest index alone
      flip_all = false;
    }
    if (flip_all) {
      for (Eigen::Index i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        if (in_f[k] ? r.lambda[i] < -tol : r.delta[i] < -tol) in_f[k] = !in_f[k];
      }
    } else {
      in_f[static_cast<std::size_t>(last)] = !in_f[static_cast<std::size_t>(last)];
    }
  }
  r.residual = ComplementarityResidual(r.lambda.cwiseMax(0.0), r.delta, lo, hi);
  r.converged = false;
  return r;
}

double CoulombResidual(const Eigen::VectorXd& lambda, const Eigen::VectorXd& delta,
                       const Eigen::VectorXd& mu) {
  double worst = 0;
  for (Eigen::Index c = 0; c < mu.size(); ++c) {
    const double ln = lambda[3 * c], dn = delta[3 * c];
    const Eigen::Vector2d lt = lambda.segment<2>(3 * c + 1), dt = delta.segment<2>(3 * c + 1);
    if (ln <= 0) {
      worst = std::max(worst, std::max(0.0, -dn));
      continue;
    }
    double v = std::abs(dn);
    const double limit = mu[c] * ln;
    if (limit <= 0) {
      // frictionless: no tangential condition
    } else if (lt.norm() < limit * (1 - 1e-9)) {
      v = std::max(v, dt.norm());  // sticks: no slip
    } else {
      v = std::max(v, (dt + dt.norm() * lt.normalized()).norm());  // slip opposite the force
    }
    worst = std::max(worst, v);
  }
  return worst;
}

namespace {

/// The exact solution of one contact's Coulomb problem, delta = w lambda + q (the other contacts
/// held): separated, sticking (w lambda = -q) or sliding on the cone at the angle phi where the
/// slip is opposite the friction force. The sliding angle is bracketed on a scan of the circle
/// that starts at the sticking force's direction and refined by bisection; if the cone has no
/// consistent angle (w far from isotropic), the sticking force projected on the cone.
Eigen::Vector3d SolveOneContact(const Eigen::Matrix3d& w, const Eigen::Matrix3d& w_inverse,
                                const Eigen::Vector3d& q, double mu) {
  if (mu <= 0) return Eigen::Vector3d(std::max(0.0, -q[0] / w(0, 0)), 0, 0);
  const Eigen::Vector3d stick = -(w_inverse * q);
  if (stick[0] > 0 && stick.tail<2>().norm() <= mu * stick[0]) return stick;
  // Separated is consistent when the gap without this contact's force is open.
  if (q[0] >= 0) return Eigen::Vector3d::Zero();
  auto lambda_at = [&](double phi, Eigen::Vector3d& l) {
    const Eigen::Vector3d dir(1, mu * std::cos(phi), mu * std::sin(phi));
    const double push = w.row(0).dot(dir);
    if (!(push > 0)) return false;
    l = (-q[0] / push) * dir;  // delta_n = 0
    return true;
  };
  // Slip component across the force direction (zero at a solution) and along it (< 0).
  auto slip = [&](double phi, double& across, double& along) {
    Eigen::Vector3d l;
    if (!lambda_at(phi, l)) return false;
    const Eigen::Vector3d d = w * l + q;
    across = -std::sin(phi) * d[1] + std::cos(phi) * d[2];
    along = std::cos(phi) * d[1] + std::sin(phi) * d[2];
    return true;
  };
  const double start = std::atan2(stick[2], stick[1]);
  constexpr int kSamples = 32;
  double a = start, across_a = 0, along_a = 0;
  bool ok_a = slip(a, across_a, along_a);
  double best_phi = 0, best_distance = 1e300;
  for (int k = 1; k <= kSamples; ++k) {
    double b = start + 2 * M_PI * k / kSamples, across_b = 0, along_b = 0;
    const bool ok_b = slip(b, across_b, along_b);
    if (ok_a && ok_b && (across_a > 0) != (across_b > 0)) {
      double lo = a, hi = b, across_lo = across_a;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        double across_mid = 0, along_mid = 0;
        if (!slip(mid, across_mid, along_mid)) break;
        if ((across_mid > 0) == (across_lo > 0)) {
          lo = mid;
          across_lo = across_mid;
        } else {
          hi = mid;
        }
      }
      double across_r = 0, along_r = 0;
      const double distance = std::min(lo - start, 2 * M_PI - (lo - start));
      if (slip(lo, across_r, along_r) && along_r <= 0 && distance < best_distance) {
        best_distance = distance;
        best_phi = lo;
      }
    }
    a = b;
    across_a = across_b;
    along_a = along_b;
    ok_a = ok_b;
  }
  Eigen::Vector3d l;
  if (best_distance < 1e300 && lambda_at(best_phi, l)) return l;
  Eigen::Vector3d projected(std::max(0.0, stick[0]), 0, 0);
  const double size = stick.tail<2>().norm();
  if (projected[0] > 0 && size > 0) projected.tail<2>() = stick.tail<2>() * (mu * projected[0] / size);
  return projected;
}

}  // namespace

PgsResult SolveCoulombPgs(const Eigen::MatrixXd& w, const Eigen::VectorXd& delta_free,
                          const Eigen::VectorXd& mu, const Eigen::VectorXd& lambda0,
                          const PgsOptions& options) {
  const Eigen::Index n = delta_free.size(), m = mu.size();
  PLIANT_ASSERT(n == 3 * m && w.rows() == n && w.cols() == n);
  PgsResult r;
  r.lambda = lambda0.size() == n ? lambda0 : Eigen::VectorXd::Zero(n);
  // Per contact: its 3x3 block and that block's inverse; a contact whose normal diagonal is
  // not positive (a point on fixed dofs) keeps no force.
  std::vector<Eigen::Matrix3d> block(static_cast<std::size_t>(m)), inverse(block.size());
  std::vector<bool> usable(block.size(), true);
  for (Eigen::Index c = 0; c < m; ++c) {
    const auto i = static_cast<std::size_t>(c);
    block[i] = w.block<3, 3>(3 * c, 3 * c);
    Eigen::FullPivLU<Eigen::Matrix3d> lu(block[i]);
    if (!(block[i](0, 0) > 0) || !lu.isInvertible()) {
      usable[i] = false;
      ++r.degenerate_rows;
      r.lambda.segment<3>(3 * c).setZero();
      continue;
    }
    inverse[i] = lu.inverse();
  }
  r.delta = w * r.lambda + delta_free;
  const double scale = std::max(delta_free.lpNorm<Eigen::Infinity>(), 1e-300);
  r.residual = CoulombResidual(r.lambda, r.delta, mu);
  for (int it = 0; it < options.max_iterations && r.residual > options.tolerance * scale; ++it) {
    for (Eigen::Index c = 0; c < m; ++c) {
      const auto i = static_cast<std::size_t>(c);
      if (!usable[i]) continue;
      auto lc = r.lambda.segment<3>(3 * c);
      const Eigen::Vector3d q =
          w.middleRows<3>(3 * c) * r.lambda + delta_free.segment<3>(3 * c) - block[i] * lc;
      lc = SolveOneContact(block[i], inverse[i], q, mu[c]);
    }
    r.iterations = it + 1;
    r.delta = w * r.lambda + delta_free;
    r.residual = CoulombResidual(r.lambda, r.delta, mu);
  }
  r.converged = r.residual <= options.tolerance * scale;
  return r;
}

}  // namespace pliant::inverse

#include "pliant/inverse/contact_qp.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <Eigen/Cholesky>

#include "pliant/core/error.h"
#include "pliant/inverse/contact_pgs.h"

namespace pliant::inverse {

std::string_view ContactQpStatusName(ContactQpStatus status) {
  switch (status) {
    case ContactQpStatus::kOptimal: return "optimal";
    case ContactQpStatus::kInfeasibleRelaxed: return "infeasible_relaxed";
    case ContactQpStatus::kNotConverged: return "contact_not_converged";
    case ContactQpStatus::kQpFailed: return "qp_failed";
  }
  return "qp_failed";
}

void BuildInverseContactQp(const InverseQpInput& input, const ContactBlocks& contacts,
                           const std::vector<char>& touching, QpProblem* problem) {
  const ComplianceBlocks& b = *input.blocks;
  const Eigen::Index na = b.w_aa.rows();
  const Eigen::Index ne = b.w_ea.rows();
  const Eigen::Index nc = contacts.size();
  PLIANT_ASSERT(contacts.w_cc.rows() == nc && contacts.w_cc.cols() == nc);
  PLIANT_ASSERT(contacts.w_ca.rows() == nc && contacts.w_ca.cols() == na);
  PLIANT_ASSERT(contacts.w_ec.rows() == ne && contacts.w_ec.cols() == nc);
  PLIANT_ASSERT(static_cast<Eigen::Index>(touching.size()) == nc);
  // The actuator part (bounds, stroke windows, its Hessian and gradient) as without contacts.
  QpProblem base;
  InverseQpWorkspace ws;
  BuildInverseQp(input, &base, &ws);
  const Eigen::Index n = na + nc;
  QpProblem& p = *problem;
  // W_e = [W_ea W_ec]: H = W_e^T Q W_e + epsilon blkdiag(W_aa, 0), g = W_e^T Q e_free.
  Eigen::MatrixXd w_e(ne, n);
  w_e << b.w_ea, contacts.w_ec;
  const Eigen::MatrixXd qw = input.weights.asDiagonal() * w_e;
  p.hessian.noalias() = w_e.transpose() * qw;
  p.hessian.topLeftCorner(na, na) += input.epsilon * b.w_aa;
  p.hessian = 0.5 * (p.hessian + p.hessian.transpose()).eval();
  p.gradient.noalias() = qw.transpose() * ws.effector_error;
  p.lower.resize(n);
  p.upper.resize(n);
  p.lower.head(na) = base.lower;
  p.upper.head(na) = base.upper;
  for (Eigen::Index c = 0; c < nc; ++c) {
    p.lower[na + c] = 0;
    p.upper[na + c] = touching[c] ? kInf : 0.0;
  }
  // Rows: the strokes [W_aa W_ac] lambda in their windows, then the gaps [W_ca W_cc] lambda
  // + g_free, = 0 on S and >= 0 off it.
  p.rows.resize(na + nc, n);
  p.rows.topLeftCorner(na, na) = b.w_aa;
  p.rows.topRightCorner(na, nc) = contacts.w_ca.transpose();
  p.rows.bottomLeftCorner(nc, na) = contacts.w_ca;
  p.rows.bottomRightCorner(nc, nc) = contacts.w_cc;
  p.row_lower.resize(na + nc);
  p.row_upper.resize(na + nc);
  p.row_lower.head(na) = base.row_lower;
  p.row_upper.head(na) = base.row_upper;
  for (Eigen::Index c = 0; c < nc; ++c) {
    p.row_lower[na + c] = -contacts.gap_free[c];
    p.row_upper[na + c] = touching[c] ? -contacts.gap_free[c] : kInf;
  }
}

void PredictWithContacts(const InverseQpInput& input, const ContactBlocks& contacts,
                         const Eigen::VectorXd& lambda_a, const Eigen::VectorXd& lambda_c,
                         InversePrediction* out) {
  Predict(input, lambda_a, out);
  if (contacts.size() == 0) return;
  out->effectors.noalias() += contacts.w_ec * lambda_c;
  out->strokes.noalias() += contacts.w_ca.transpose() * lambda_c;
  out->residual = std::sqrt(
      (input.weights.array() * (out->effectors - input.targets).array().square()).sum());
}

double InverseContactObjective(const InverseQpInput& input, const ContactBlocks& contacts,
                               const Eigen::VectorXd& lambda_a, const Eigen::VectorXd& lambda_c) {
  InversePrediction pred;
  PredictWithContacts(input, contacts, lambda_a, lambda_c, &pred);
  return 0.5 * pred.residual * pred.residual +
         0.5 * input.epsilon * lambda_a.dot(input.blocks->w_aa * lambda_a);
}

std::vector<char> ContactSetUnder(const ContactBlocks& contacts, const Eigen::VectorXd& lambda_a,
                                  int pgs_iterations, Eigen::VectorXd* lambda_c) {
  const Eigen::Index nc = contacts.size();
  std::vector<char> touching(static_cast<std::size_t>(nc), 0);
  if (nc == 0) {
    if (lambda_c != nullptr) lambda_c->resize(0);
    return touching;
  }
  Eigen::VectorXd free = contacts.gap_free;
  if (lambda_a.size() == contacts.w_ca.cols()) free.noalias() += contacts.w_ca * lambda_a;
  PgsResult r = SolveUnilateralLcp(contacts.w_cc, free);
  if (!r.converged) {  // W_cc not numerically definite (duplicated rows): Gauss-Seidel
    PgsOptions o;
    o.max_iterations = pgs_iterations;
    r = SolveContactPgs(contacts.w_cc, free, Eigen::VectorXd::Zero(nc),
                        Eigen::VectorXd::Constant(nc, kInf), Eigen::VectorXd(), o);
  }
  for (Eigen::Index c = 0; c < nc; ++c) touching[static_cast<std::size_t>(c)] = r.lambda[c] > 0;
  if (lambda_c != nullptr) *lambda_c = r.lambda;
  return touching;
}

namespace {

/// One QP(S) solved: the point (lambda_a, lambda_c) and the multipliers of the full QP(S) that
/// the moves read (the convention of qp.h: grad = A^T mu_rows + mu_bounds).
struct Round {
  QpStatus status = QpStatus::kInvalidProblem;
  Eigen::VectorXd x;            ///< na + nc
  Eigen::VectorXd gap_mu;       ///< nc, of the gap rows (= 0 on S, >= 0 off it)
  Eigen::VectorXd force_mu;     ///< nc, of the force bounds (>= 0 on S, = 0 off it)
  std::vector<char> gap_active; ///< nc, the gap row in the working set (always on S)
  Eigen::VectorXd gaps;         ///< nc (m)
  double dual_scale = 0;        ///< max(|grad F|, |H x|) of the full QP(S) at x
};

/// QP(S) as one problem in (lambda_a, lambda_c) (BuildInverseContactQp).
void SolveFull(const InverseQpInput& input, const ContactBlocks& contacts,
               const std::vector<char>& touching, QpSolver& qp, const QpOptions& options,
               QpProblem& problem, QpResult& result, Round& r) {
  const Eigen::Index na = input.blocks->w_aa.rows(), nc = contacts.size();
  BuildInverseContactQp(input, contacts, touching, &problem);
  qp.Solve(problem, options, &result);
  r.status = result.status;
  if (result.status != QpStatus::kOptimal && result.status != QpStatus::kInfeasibleRelaxed)
    return;
  r.x = result.x;
  r.gap_mu = result.row_multipliers.tail(nc);
  r.force_mu = result.bound_multipliers.tail(nc);
  r.gap_active.assign(static_cast<std::size_t>(nc), 1);
  for (Eigen::Index c = 0; c < nc; ++c)
    if (!touching[static_cast<std::size_t>(c)])
      r.gap_active[static_cast<std::size_t>(c)] = result.row_active[na + c] != QpActive::kInactive;
  r.gaps = (problem.rows.bottomRows(nc) * r.x).array() + contacts.gap_free.array();
  r.dual_scale = std::max({problem.gradient.lpNorm<Eigen::Infinity>(),
                           (problem.hessian * r.x).lpNorm<Eigen::Infinity>(), 1e-300});
}

/// QP(S) with the touching forces eliminated: on S, g_S = 0 gives lambda_S = P lambda_a + p
/// (W_SS definite), so the QP is in lambda_a alone, with one row per contact: lambda_c >= 0 on
/// S, g_c >= 0 off it. Its multipliers are those of the full QP(S) for the rows it keeps (an
/// elimination by equalities leaves them unchanged); the gap multipliers on S and the force
/// multipliers off S follow from the full stationarity in lambda_c. False when W_SS is not
/// numerically definite (duplicated rows): then the full problem is solved instead.
bool SolveReduced(const InverseQpInput& input, const ContactBlocks& contacts,
                  const std::vector<char>& touching, QpSolver& qp, const QpOptions& options,
                  QpProblem& problem, QpResult& result, Round& r) {
  const ComplianceBlocks& b = *input.blocks;
  const Eigen::Index na = b.w_aa.rows(), ne = b.w_ea.rows(), nc = contacts.size();
  std::vector<Eigen::Index> in_s, off_s;
  for (Eigen::Index c = 0; c < nc; ++c)
    (touching[static_cast<std::size_t>(c)] ? in_s : off_s).push_back(c);
  const auto ns = static_cast<Eigen::Index>(in_s.size());
  Eigen::MatrixXd w_ss(ns, ns), w_sa(ns, na), w_es(ne, ns);
  Eigen::VectorXd g_s(ns);
  for (Eigen::Index i = 0; i < ns; ++i) {
    for (Eigen::Index j = 0; j < ns; ++j) w_ss(i, j) = contacts.w_cc(in_s[i], in_s[j]);
    w_sa.row(i) = contacts.w_ca.row(in_s[i]);
    w_es.col(i) = contacts.w_ec.col(in_s[i]);
    g_s[i] = contacts.gap_free[in_s[i]];
  }
  Eigen::LLT<Eigen::MatrixXd> llt(w_ss);
  if (ns > 0) {
    if (llt.info() != Eigen::Success) return false;
    const Eigen::VectorXd l = llt.matrixLLT().diagonal();
    if (l.minCoeff() * l.minCoeff() < 1e-12 * w_ss.diagonal().maxCoeff()) return false;
  }
  const Eigen::MatrixXd pm = ns > 0 ? Eigen::MatrixXd(-llt.solve(w_sa)) : Eigen::MatrixXd(0, na);
  const Eigen::VectorXd pv = ns > 0 ? Eigen::VectorXd(-llt.solve(g_s)) : Eigen::VectorXd(0);
  // Effectors and strokes as affine maps of lambda_a.
  const Eigen::MatrixXd e_map = b.w_ea + w_es * pm;
  const Eigen::VectorXd e_err = b.effector_free + w_es * pv - input.targets;
  QpProblem base;
  InverseQpWorkspace ws;
  BuildInverseQp(input, &base, &ws);
  const Eigen::MatrixXd qe = input.weights.asDiagonal() * e_map;
  problem.hessian.noalias() = e_map.transpose() * qe;
  problem.hessian += input.epsilon * b.w_aa;
  problem.hessian = 0.5 * (problem.hessian + problem.hessian.transpose()).eval();
  problem.gradient.noalias() = qe.transpose() * e_err;
  problem.lower = base.lower;
  problem.upper = base.upper;
  problem.rows.resize(na + nc, na);
  problem.row_lower.resize(na + nc);
  problem.row_upper.resize(na + nc);
  const Eigen::MatrixXd w_as = w_sa.transpose();
  problem.rows.topRows(na) = b.w_aa + w_as * pm;
  const Eigen::VectorXd shift = w_as * pv;
  problem.row_lower.head(na) = base.row_lower - shift;
  problem.row_upper.head(na) = base.row_upper - shift;
  Eigen::Index k = 0;
  Eigen::RowVectorXd w_cs(ns);
  for (Eigen::Index c = 0; c < nc; ++c) {
    if (touching[static_cast<std::size_t>(c)]) {  // lambda_c = P_k lambda_a + p_k >= 0
      problem.rows.row(na + c) = pm.row(k);
      problem.row_lower[na + c] = -pv[k];
      ++k;
    } else {  // g_c = (W_ca + W_cS P) lambda_a + g_c + W_cS p >= 0
      for (Eigen::Index j = 0; j < ns; ++j) w_cs[j] = contacts.w_cc(c, in_s[j]);
      problem.rows.row(na + c) = contacts.w_ca.row(c) + w_cs * pm;
      problem.row_lower[na + c] = -(contacts.gap_free[c] + w_cs.dot(pv));
    }
    problem.row_upper[na + c] = kInf;
  }
  qp.Solve(problem, options, &result);
  r.status = result.status;
  if (result.status != QpStatus::kOptimal && result.status != QpStatus::kInfeasibleRelaxed)
    return true;
  // The full point.
  r.x = Eigen::VectorXd::Zero(na + nc);
  r.x.head(na) = result.x;
  const Eigen::VectorXd lambda_s = pm * result.x + pv;
  for (Eigen::Index i = 0; i < ns; ++i) r.x[na + in_s[i]] = lambda_s[i];
  const Eigen::VectorXd lambda_c = r.x.tail(nc);
  r.gaps = contacts.gap_free + contacts.w_ca * result.x + contacts.w_cc * lambda_c;
  // The full multipliers: kept rows as they are; on S, W_SS mu_gS = dF/dlambda_S - (strokes'
  // share) - (off rows' share) - mu_forceS; off S, mu_force from the same stationarity.
  const Eigen::VectorXd mu_stroke = result.row_multipliers.head(na);
  const Eigen::VectorXd mu_rows = result.row_multipliers.tail(nc);
  const Eigen::VectorXd residual =
      b.w_ea * result.x + contacts.w_ec * lambda_c + b.effector_free - input.targets;
  const Eigen::VectorXd grad_c =
      contacts.w_ec.transpose() * (input.weights.asDiagonal() * residual);
  r.gap_mu = Eigen::VectorXd::Zero(nc);
  r.force_mu = Eigen::VectorXd::Zero(nc);
  for (Eigen::Index c : off_s) r.gap_mu[c] = mu_rows[c];
  for (Eigen::Index i = 0; i < ns; ++i) r.force_mu[in_s[i]] = mu_rows[in_s[i]];
  const Eigen::VectorXd stroke_share = contacts.w_ca * mu_stroke;  // W_aC^T mu_stroke
  if (ns > 0) {
    Eigen::VectorXd rhs(ns);
    for (Eigen::Index i = 0; i < ns; ++i) {
      const Eigen::Index c = in_s[i];
      double off_share = 0;
      for (Eigen::Index o : off_s) off_share += contacts.w_cc(o, c) * r.gap_mu[o];
      rhs[i] = grad_c[c] - stroke_share[c] - off_share - r.force_mu[c];
    }
    const Eigen::VectorXd mu_gs = llt.solve(rhs);
    for (Eigen::Index i = 0; i < ns; ++i) r.gap_mu[in_s[i]] = mu_gs[i];
  }
  for (Eigen::Index o : off_s)
    r.force_mu[o] = grad_c[o] - stroke_share[o] - contacts.w_cc.row(o).dot(r.gap_mu);
  r.gap_active.assign(static_cast<std::size_t>(nc), 1);
  for (Eigen::Index o : off_s)
    r.gap_active[static_cast<std::size_t>(o)] = result.row_active[na + o] != QpActive::kInactive;
  // The dual scale of the full QP(S) at the point: |grad F| and |H x| in (lambda_a, lambda_c).
  Eigen::VectorXd grad(na + nc), hx(na + nc);
  const Eigen::VectorXd qr = input.weights.asDiagonal() * residual;
  grad.head(na) = b.w_ea.transpose() * qr + input.epsilon * (b.w_aa * result.x);
  grad.tail(nc) = grad_c;
  const Eigen::VectorXd we_x = b.w_ea * result.x + contacts.w_ec * lambda_c;
  const Eigen::VectorXd qwx = input.weights.asDiagonal() * we_x;
  hx.head(na) = b.w_ea.transpose() * qwx + input.epsilon * (b.w_aa * result.x);
  hx.tail(nc) = contacts.w_ec.transpose() * qwx;
  r.dual_scale = std::max({grad.lpNorm<Eigen::Infinity>(), hx.lpNorm<Eigen::Infinity>(), 1e-300});
  return true;
}

/// The outer contact-set iteration from one first guess.
ContactQpResult Descend(const InverseQpInput& input, const ContactBlocks& contacts,
                        std::vector<char> touching, QpSolver& qp,
                        const ContactQpOptions& options) {
  const Eigen::Index na = input.blocks->w_aa.rows();
  const Eigen::Index nc = contacts.size();
  ContactQpResult out;
  std::set<std::vector<char>> seen;
  QpProblem problem;
  Round r;
  for (;;) {
    seen.insert(touching);
    if (!options.eliminate ||
        !SolveReduced(input, contacts, touching, qp, options.qp, problem, out.qp, r))
      SolveFull(input, contacts, touching, qp, options.qp, problem, out.qp, r);
    ++out.rounds;
    out.qp_iterations += out.qp.iterations;
    out.last_qp_status = out.qp.status;
    if (r.status != QpStatus::kOptimal && r.status != QpStatus::kInfeasibleRelaxed) {
      out.status = ContactQpStatus::kQpFailed;
      break;
    }
    const Eigen::VectorXd& x = r.x;
    const double mu_tol = options.multiplier_tolerance * r.dual_scale;
    const double force_tol =
        options.force_tolerance * std::max(1.0, x.lpNorm<Eigen::Infinity>());
    const double gap_tol =
        1e-12 * std::max(contacts.gap_free.lpNorm<Eigen::Infinity>(), 1e-300);
    std::vector<char> next = touching;
    bool moved = false;
    for (Eigen::Index c = 0; c < nc; ++c) {
      const auto i = static_cast<std::size_t>(c);
      const double force = x[na + c];
      if (touching[i]) {
        // Pushing nothing while the QP would rather open the gap, or (an infeasible QP(S),
        // relaxed) pulling: release the row.
        if ((force <= force_tol && r.gap_mu[c] < -mu_tol) || force < -force_tol) {
          next[i] = 0;
          moved = true;
        }
      } else if ((r.gap_active[i] && r.force_mu[c] < -mu_tol) || r.gaps[c] < -gap_tol) {
        // Touching with no force while the QP would rather push through it, or (relaxed)
        // penetrating without a force: let it push.
        next[i] = 1;
        moved = true;
      }
    }
    const bool relaxed = r.status == QpStatus::kInfeasibleRelaxed;
    if (!moved) {
      out.status = relaxed ? ContactQpStatus::kInfeasibleRelaxed : ContactQpStatus::kOptimal;
      break;
    }
    if (out.rounds >= options.max_rounds || seen.count(next) > 0) {
      out.status = ContactQpStatus::kNotConverged;
      break;
    }
    touching = std::move(next);
  }
  out.touching = touching;
  if (r.x.size() == na + nc) {
    out.lambda_a = r.x.head(na);
    out.lambda_c = r.x.tail(nc).cwiseMax(0.0);
  } else {
    out.lambda_a = Eigen::VectorXd::Zero(na);
    out.lambda_c = Eigen::VectorXd::Zero(nc);
  }
  out.gaps = contacts.gap_free;
  if (nc > 0) {
    out.gaps.noalias() += contacts.w_ca * out.lambda_a;
    out.gaps.noalias() += contacts.w_cc * out.lambda_c;
  }
  out.objective = InverseContactObjective(input, contacts, out.lambda_a, out.lambda_c);
  out.complementarity = ComplementarityResidual(out.lambda_c, out.gaps,
                                                Eigen::VectorXd::Zero(nc),
                                                Eigen::VectorXd::Constant(nc, kInf));
  return out;
}

}  // namespace

ContactQpResult SolveInverseContactQp(const InverseQpInput& input, const ContactBlocks& contacts,
                                      std::vector<char> touching, QpSolver& qp,
                                      const ContactQpOptions& options) {
  const Eigen::Index na = input.blocks->w_aa.rows();
  const Eigen::Index nc = contacts.size();
  if (nc == 0) return Descend(input, contacts, {}, qp, options);
  // The force bounds of this step, for the first guesses' forces.
  QpProblem plain;
  InverseQpWorkspace ws;
  BuildInverseQp(input, &plain, &ws);
  std::vector<std::vector<char>> starts;
  if (static_cast<Eigen::Index>(touching.size()) == nc) {
    starts.push_back(std::move(touching));
  } else {
    Eigen::VectorXd previous = input.lambda_prev.size() == na
                                   ? input.lambda_prev
                                   : Eigen::VectorXd(Eigen::VectorXd::Zero(na));
    previous = previous.cwiseMax(plain.lower).cwiseMin(plain.upper);
    starts.push_back(ContactSetUnder(contacts, previous, options.pgs_iterations));
  }
  if (options.explore) {
    QpSolver cold;
    const QpResult free = cold.Solve(plain, options.qp);
    if ((free.status == QpStatus::kOptimal || free.status == QpStatus::kInfeasibleRelaxed) &&
        free.x.allFinite()) {
      std::vector<char> s = ContactSetUnder(contacts, free.x, options.pgs_iterations);
      if (s != starts.front()) starts.push_back(std::move(s));
    }
  }
  ContactQpResult best;
  for (std::size_t k = 0; k < starts.size(); ++k) {
    ContactQpResult r = Descend(input, contacts, starts[k], qp, options);
    const bool usable = r.status != ContactQpStatus::kQpFailed;
    const bool best_usable = k > 0 && best.status != ContactQpStatus::kQpFailed;
    // The lower objective among complementary points (an infeasible QP(S) only if nothing
    // else); ties keep the first guess, for continuity between ticks.
    const auto rank = [](const ContactQpResult& x) {
      return x.status == ContactQpStatus::kQpFailed ? 2
             : x.status == ContactQpStatus::kInfeasibleRelaxed ? 1 : 0;
    };
    const int rounds = best.rounds + r.rounds, iterations = best.qp_iterations + r.qp_iterations;
    if (k == 0 || (usable && (!best_usable || rank(r) < rank(best) ||
                              (rank(r) == rank(best) &&
                               r.objective < best.objective - 1e-12 * std::abs(best.objective))))) {
      best = std::move(r);
    }
    best.rounds = k == 0 ? best.rounds : rounds;
    best.qp_iterations = k == 0 ? best.qp_iterations : iterations;
    best.starts = static_cast<int>(k + 1);
  }
  return best;
}

}  // namespace pliant::inverse

#include "pliant/inverse/contact_qp.h"

#include <algorithm>
#include <cmath>
#include <set>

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
  PgsOptions o;
  o.max_iterations = pgs_iterations;
  const PgsResult r = SolveContactPgs(contacts.w_cc, free, Eigen::VectorXd::Zero(nc),
                                      Eigen::VectorXd::Constant(nc, kInf), Eigen::VectorXd(), o);
  for (Eigen::Index c = 0; c < nc; ++c) touching[static_cast<std::size_t>(c)] = r.lambda[c] > 0;
  if (lambda_c != nullptr) *lambda_c = r.lambda;
  return touching;
}

namespace {

/// The outer contact-set iteration from one first guess.
ContactQpResult Descend(const InverseQpInput& input, const ContactBlocks& contacts,
                        std::vector<char> touching, QpSolver& qp,
                        const ContactQpOptions& options) {
  const Eigen::Index na = input.blocks->w_aa.rows();
  const Eigen::Index nc = contacts.size();
  ContactQpResult out;
  std::set<std::vector<char>> seen;
  QpProblem problem;
  for (;;) {
    seen.insert(touching);
    BuildInverseContactQp(input, contacts, touching, &problem);
    qp.Solve(problem, options.qp, &out.qp);
    ++out.rounds;
    out.qp_iterations += out.qp.iterations;
    out.last_qp_status = out.qp.status;
    if (out.qp.status != QpStatus::kOptimal && out.qp.status != QpStatus::kInfeasibleRelaxed) {
      out.status = ContactQpStatus::kQpFailed;
      break;
    }
    const Eigen::VectorXd& x = out.qp.x;
    // The dual scale of qp.h: multipliers are compared with the gradient's size.
    const double dual_scale = std::max({problem.gradient.lpNorm<Eigen::Infinity>(),
                                        (problem.hessian * x).lpNorm<Eigen::Infinity>(),
                                        1e-300});
    const double mu_tol = options.multiplier_tolerance * dual_scale;
    const double force_tol =
        options.force_tolerance * std::max(1.0, x.lpNorm<Eigen::Infinity>());
    const Eigen::VectorXd a_x = problem.rows * x;
    const double gap_tol =
        1e-12 * std::max(contacts.gap_free.lpNorm<Eigen::Infinity>(), 1e-300);
    std::vector<char> next = touching;
    bool moved = false;
    for (Eigen::Index c = 0; c < nc; ++c) {
      const auto i = static_cast<std::size_t>(c);
      const Eigen::Index var = na + c, row = na + c;
      if (touching[i]) {
        // Pushing nothing while the QP would rather open the gap: release the row.
        if (x[var] <= force_tol && out.qp.row_multipliers[row] < -mu_tol) {
          next[i] = 0;
          moved = true;
        }
      } else if ((out.qp.row_active[row] != QpActive::kInactive &&
                  out.qp.bound_multipliers[var] < -mu_tol) ||
                 a_x[row] < problem.row_lower[row] - gap_tol) {
        // Touching with no force while the QP would rather push through it, or (an infeasible
        // QP(S), relaxed) penetrating without a force: let it push.
        next[i] = 1;
        moved = true;
      }
    }
    const bool relaxed = out.qp.status == QpStatus::kInfeasibleRelaxed;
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
  const Eigen::VectorXd& x = out.qp.x;
  if (x.size() == na + nc) {
    out.lambda_a = x.head(na);
    out.lambda_c = x.tail(nc).cwiseMax(0.0);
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

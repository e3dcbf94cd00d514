// The inverse problem with unilateral contacts: force-controlled fingertips (the QP's lambda_a,
// inverse_qp.h) while the object touches rigid shapes that can only push (a table, the palm)
// through Lagrange rows of the same problem [Coevoet et al., "Optimization-based inverse model
// of soft robots with contact handling", IEEE RA-L 2017; Ficuciello et al. 2018, Sec. VI].
//
// Unknowns lambda = (lambda_a, lambda_c): na actuator forces and nc normal contact forces. One
// linearisation (compliance.h, the contact rows among the right-hand sides) gives
//
//   delta_e = W_ea lambda_a + W_ec lambda_c + e_free        (effectors, m)
//   delta_a = W_aa lambda_a + W_ac lambda_c + a_free        (actuator strokes, m)
//   g       = W_ca lambda_a + W_cc lambda_c + g_free        (contact gaps, m)
//
// and the problem is a QP with complementarity constraints (an MPCC):
//
//   minimise 1/2 |delta_e - p_des|_Q^2 + epsilon/2 lambda_a^T W_aa lambda_a
//   s.t.     the actuator force and stroke limits of inverse_qp.h,
//            0 <= lambda_c  complementary to  g >= 0.
//
// Solved by an outer iteration over the contact set S around the active-set QpSolver: for a
// guess S of touching rows, the QP(S) with
//   c in S:      lambda_c >= 0  and  g_c = 0   (the table pushes as much as needed)
//   c not in S:  lambda_c = 0   and  g_c >= 0  (no force, no penetration)
// whose solution satisfies the complementarity conditions by construction. Then S changes where
// the QP's multipliers show that the other branch is better (strong stationarity fails):
//   c in S with lambda_c = 0 whose row multiplier wants g_c > 0    -> leaves S (separates);
//   c not in S with g_c = 0 whose bound multiplier wants lambda_c > 0 -> enters S (pushes).
// Both moves keep the current point feasible for the new QP(S'), and the dropped constraint's
// wrong-signed multiplier gives a descent direction, so the objective strictly decreases from
// one S to the next and no S repeats: the iteration ends, in finitely many rounds, at a point
// where no flip of a contact state improves (a strongly stationary point of the MPCC, the
// claim that can be made: an MPCC's global optimum is not found by local steps). A cap on the
// rounds reports `contact_not_converged` with the last (complementary) point.
//
// Each QP(S) is solved in lambda_a alone: g_S = 0 gives lambda_S = -W_SS^-1 (g_S_free +
// W_Sa lambda_a) (W_SS definite), leaving na unknowns and one row per contact (lambda_c >= 0 on
// S, g_c >= 0 off it) instead of na + nc unknowns: the active-set solver's cost grows with the
// cube of its unknowns, and there are 25 table rows for one fingertip in the table scene. The
// eliminated equalities leave the other multipliers unchanged, and the two the moves also read
// (of g_c = 0 on S, of lambda_c = 0 off S) follow from the stationarity in lambda_c. With rows
// that make W_SS singular (duplicates) the full problem is solved.
//
// The descent stops at the first such point, and which one depends on the first guess: a row
// in S that carries weight (lambda_c > 0) never leaves S by itself, even if lifting that part
// of the object off the table is what the target needs (the objective is flat along the
// forces that keep g_c = 0). So two first guesses are descended and the lower objective kept:
//  - the caller's set (the previous tick's S on the same linearisation) or else the solution
//    of the contact LCP under the previous actuator forces (principal pivoting,
//    contact_pgs.h), for which QP(S) is feasible at lambda_a_prev: continuity;
//  - the contact LCP's set under the forces the QP chooses without contacts (the actuator
//    blocks alone): where the actuators would lift or press if nothing held the object, the
//    other branch.
#pragma once

#include <Eigen/Core>
#include <string_view>
#include <vector>

#include "pliant/inverse/inverse_qp.h"
#include "pliant/inverse/qp.h"

namespace pliant::inverse {

/// The contact part of one linearisation: rows c of the unilateral contacts.
struct ContactBlocks {
  Eigen::MatrixXd w_cc;      ///< nc x nc (m/N), symmetric positive semidefinite
  Eigen::MatrixXd w_ca;      ///< nc x na (m/N); W_ac = W_ca^T
  Eigen::MatrixXd w_ec;      ///< ne x nc (m/N)
  Eigen::VectorXd gap_free;  ///< nc, the gaps without actuator or contact force (m)

  Eigen::Index size() const { return gap_free.size(); }
};

enum class ContactQpStatus {
  kOptimal,              ///< QP(S) optimal and no contact state to flip
  kInfeasibleRelaxed,    ///< the last QP(S) was infeasible (qp.h's elastic solution)
  kNotConverged,         ///< the round cap was reached (the point is complementary)
  kQpFailed,             ///< the QP returned unbounded, max_iterations or invalid_problem
};
/// "optimal", "infeasible_relaxed", "contact_not_converged", "qp_failed".
std::string_view ContactQpStatusName(ContactQpStatus status);

struct ContactQpOptions {
  QpOptions qp;              ///< of each QP(S)
  int max_rounds = 30;       ///< QP(S) solves
  /// A force below this times max(1, |lambda|_inf) counts as zero (N).
  double force_tolerance = 1e-9;
  /// A multiplier below this times the QP's dual scale counts as zero.
  double multiplier_tolerance = 1e-8;
  int pgs_iterations = 2000;  ///< Gauss-Seidel sweeps of a first guess's LCP, if pivoting fails
  /// Also descend from the contact set under the forces the QP would choose without contacts
  /// (see the top of the file), and keep the lower objective.
  bool explore = true;
  /// Solve each QP(S) in lambda_a alone, the touching forces eliminated through g_S = 0 (see
  /// the top of the file); false: as one problem in (lambda_a, lambda_c).
  bool eliminate = true;
};

struct ContactQpResult {
  ContactQpStatus status = ContactQpStatus::kQpFailed;
  Eigen::VectorXd lambda_a;     ///< na (N)
  Eigen::VectorXd lambda_c;     ///< nc (N), >= 0
  Eigen::VectorXd gaps;         ///< nc, predicted g (m)
  std::vector<char> touching;   ///< nc, the final S
  QpResult qp;                  ///< of the last QP(S) solved (reduced: x = lambda_a)
  int rounds = 0;               ///< QP(S) solves, over all first guesses
  int starts = 0;               ///< first guesses descended from
  int qp_iterations = 0;        ///< working-set changes over all rounds
  double objective = 0;         ///< the MPCC's objective at the result
  /// The largest complementarity violation (m): min(lambda_c, g) measured as a distance,
  /// max(0, -g) for a separated row, |g| for a pushing one (ComplementarityResidual).
  double complementarity = 0;
  QpStatus last_qp_status = QpStatus::kInvalidProblem;
};

/// QP(S) above for the contact set `touching` (nc entries, non-zero: in S), into `problem`.
/// The unknowns are (lambda_a, lambda_c); the rows are the na stroke rows then the nc gaps.
void BuildInverseContactQp(const InverseQpInput& input, const ContactBlocks& contacts,
                           const std::vector<char>& touching, QpProblem* problem);

/// The linear prediction for (lambda_a, lambda_c): effectors and strokes as Predict, with the
/// contact forces' share.
void PredictWithContacts(const InverseQpInput& input, const ContactBlocks& contacts,
                         const Eigen::VectorXd& lambda_a, const Eigen::VectorXd& lambda_c,
                         InversePrediction* out);

/// The first guess's contact set: the rows that push in the LCP of the contacts alone under
/// the forces lambda_a (0 <= lambda_c _|_ W_cc lambda_c + W_ca lambda_a + g_free >= 0), solved
/// by principal pivoting (contact_pgs.h), by Gauss-Seidel (`pgs_iterations` sweeps) if W_cc is
/// not numerically definite.
std::vector<char> ContactSetUnder(const ContactBlocks& contacts, const Eigen::VectorXd& lambda_a,
                                  int pgs_iterations, Eigen::VectorXd* lambda_c = nullptr);

/// The outer contact-set iteration (see the top of the file), from `touching` (empty: the LCP
/// under input.lambda_prev, or under zero forces without it). `qp` keeps its warm start.
ContactQpResult SolveInverseContactQp(const InverseQpInput& input, const ContactBlocks& contacts,
                                      std::vector<char> touching, QpSolver& qp,
                                      const ContactQpOptions& options = {});

/// The MPCC's objective 1/2 |delta_e - p_des|_Q^2 + epsilon/2 lambda_a^T W_aa lambda_a.
double InverseContactObjective(const InverseQpInput& input, const ContactBlocks& contacts,
                               const Eigen::VectorXd& lambda_a, const Eigen::VectorXd& lambda_c);

}  // namespace pliant::inverse

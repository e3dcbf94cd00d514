#include "pliant/inverse/qp.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

namespace pliant::inverse {

std::string_view QpStatusName(QpStatus status) {
  switch (status) {
    case QpStatus::kOptimal:
      return "optimal";
    case QpStatus::kInfeasibleRelaxed:
      return "infeasible_relaxed";
    case QpStatus::kUnbounded:
      return "unbounded";
    case QpStatus::kMaxIterations:
      return "max_iterations";
    case QpStatus::kInvalidProblem:
      return "invalid_problem";
  }
  return "unknown";
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = std::numeric_limits<double>::epsilon();

// Side of a working-set entry: at the lower value, at the upper value, or an equality
// (lower == upper), whose multiplier may have either sign and which is never dropped.
enum Side : signed char { kLo = -1, kEq = 0, kHi = 1 };

// The problem the active-set core sees: bounds on all variables plus general rows. Phase 1 is
// a bound-only instance (rows empty), phase 2 the user's problem with possibly shifted rows.
struct View {
  int n = 0;
  int m = 0;
  Eigen::Ref<const Eigen::MatrixXd> H;
  Eigen::Ref<const Eigen::VectorXd> g;
  Eigen::Ref<const Eigen::VectorXd> lo;
  Eigen::Ref<const Eigen::VectorXd> hi;
  Eigen::Ref<const Eigen::MatrixXd> A;
  Eigen::Ref<const Eigen::VectorXd> al;
  Eigen::Ref<const Eigen::VectorXd> au;

  double Lower(int j) const { return j < n ? lo[j] : al[j - n]; }
  double Upper(int j) const { return j < n ? hi[j] : au[j - n]; }
  template <typename V>
  double Dot(int j, const V& v) const {
    return j < n ? v[j] : A.row(j - n).dot(v.head(n));
  }
};

double MaxAbs(const Eigen::Ref<const Eigen::MatrixXd>& a) {
  return a.size() == 0 ? 0.0 : a.cwiseAbs().maxCoeff();
}

// The scale at which a constraint value is compared with one of its bounds: the magnitudes at
// play (|c| |x|_inf bounds the rounding of c.x). Only that bound counts, so that a huge finite
// bound on the other side (1e30 standing for "none") does not loosen the check.
double SideScale(double value, double bound, double cx) {
  return std::max({std::abs(value), std::abs(bound), cx, std::numeric_limits<double>::min()});
}

// Whether value violates [lo, hi] by more than tol relative (or `floor` absolute, if larger).
bool Violated(double value, double lo, double hi, double cx, double tol, double floor = 0) {
  if (value < lo) return lo - value > std::max(tol * SideScale(value, lo, cx), floor);
  if (value > hi) return value - hi > std::max(tol * SideScale(value, hi, cx), floor);
  return false;
}

}  // namespace

// Everything Solve needs, sized to the largest problem seen so far, so that a steady-state
// solve does not touch the heap. Capacity N covers phase 1 (n + m + number of crossed rows).
struct QpSolver::Workspace {
  int cap = 0;       // matrices are cap x cap, vectors cap
  int cap_rows = 0;  // row-sized vectors
  Eigen::MatrixXd H, H1, Q, R, HZ, Hr, V;
  Eigen::VectorXd g1, lo1, hi1, al2, au2, x, grad, p, u, v, lam, w, t, mu, cnorm;
  Eigen::MatrixXd empty_rows;
  Eigen::VectorXd empty_vec;
  std::vector<int> wj;            // working set: constraint index
  std::vector<signed char> ws;    // working set: side
  std::vector<signed char> in_w;  // per constraint: in the working set
  std::vector<int> prow;          // phase 1 entry -> row
  int k = 0;                      // working-set size
  // Warm start.
  bool has_prev = false;
  int prev_n = -1, prev_m = -1;
  std::vector<int> prev_j;
  std::vector<signed char> prev_s;

  void Reserve(int n, int m) {
    const int need = n + 2 * m;
    if (need > cap) {
      cap = need;
      for (Eigen::MatrixXd* a : {&H, &H1, &Q, &R, &HZ, &Hr, &V}) a->resize(cap, cap);
      for (Eigen::VectorXd* a : {&g1, &lo1, &hi1, &x, &grad, &p, &u, &v, &lam, &w, &t, &mu}) {
        a->resize(cap);
      }
      wj.resize(cap);
      ws.resize(cap);
      prow.resize(cap);
    }
    if (n + m > static_cast<int>(in_w.size())) {
      in_w.resize(n + m + cap);
      cnorm.resize(n + m + cap);
    }
    if (m > cap_rows) {
      cap_rows = m;
      al2.resize(m);
      au2.resize(m);
    }
    empty_rows.resize(0, cap);
    empty_vec.resize(0);
  }
};

namespace {

struct Tolerances {
  double primal;  // relative feasibility
  double dual;    // relative multiplier sign / reduced gradient
  double dep;     // relative size of a new constraint normal outside the working span
  double rank;    // absolute eigenvalue below which curvature counts as zero
  double neg;     // absolute eigenvalue below which H counts as indefinite
  double gmax;    // |g|_inf
  double hmax;    // |H|_max
};

// Symmetric eigen-decomposition by cyclic Jacobi rotations (a = V diag(lam) V^T) on the
// leading r x r block; allocation-free and accurate to a few ulps for the small reduced
// Hessians seen here [Golub & Van Loan, 4th ed., sec. 8.5].
void JacobiEigen(Eigen::MatrixXd& a, int r, Eigen::MatrixXd& V, Eigen::VectorXd& lam) {
  V.topLeftCorner(r, r).setIdentity();
  for (int sweep = 0; sweep < 60; ++sweep) {
    double off = 0, diag = 0;
    for (int i = 0; i < r; ++i) {
      diag += a(i, i) * a(i, i);
      for (int j = i + 1; j < r; ++j) off += a(i, j) * a(i, j);
    }
    if (off <= 1e-34 * diag || off == 0) break;
    for (int p = 0; p < r; ++p) {
      for (int q = p + 1; q < r; ++q) {
        const double apq = a(p, q);
        if (apq == 0) continue;
        const double theta = (a(q, q) - a(p, p)) / (2 * apq);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < r; ++k) {  // a <- J^T a J
          const double akp = a(k, p), akq = a(k, q);
          a(k, p) = c * akp - s * akq;
          a(k, q) = s * akp + c * akq;
        }
        for (int k = 0; k < r; ++k) {
          const double apk = a(p, k), aqk = a(q, k);
          a(p, k) = c * apk - s * aqk;
          a(q, k) = s * apk + c * aqk;
        }
        a(p, q) = a(q, p) = 0;
        for (int k = 0; k < r; ++k) {
          const double vkp = V(k, p), vkq = V(k, q);
          V(k, p) = c * vkp - s * vkq;
          V(k, q) = s * vkp + c * vkq;
        }
      }
    }
  }
  for (int i = 0; i < r; ++i) lam[i] = a(i, i);
}

// The primal active-set method of [Nocedal & Wright, 2nd ed., alg. 16.3] for a convex QP whose
// Hessian may be singular. The working set is kept linearly independent; Q = [Q1 Z] and R are
// the QR factors of its normals (A_W^T = Q1 R), Z spans the null space. On the null space the
// step solves the reduced Newton system by an eigen-decomposition: curvature <= rank tolerance
// counts as zero; when the reduced gradient has a component there the step is that descent
// direction of zero curvature (objective linear along it: blocked by a constraint or unbounded),
// otherwise the minimum-norm Newton step on the positive-curvature part.
class ActiveSet {
 public:
  ActiveSet(const View& P, QpSolver::Workspace& ws, const Tolerances& tol)
      : P_(P), w_(ws), tol_(tol), n_(P.n), nc_(P.n + P.m) {
    for (int j = 0; j < nc_; ++j) {
      w_.in_w[j] = 0;
      w_.cnorm[j] = j < n_ ? 1.0 : P_.A.row(j - n_).norm();
    }
    w_.k = 0;
    w_.Q.topLeftCorner(n_, n_).setIdentity();
  }

  // |c_j| |x|_inf, the rounding scale of c_j . x.
  double Cx(int j) const { return j < n_ ? 0.0 : w_.cnorm[j] * MaxAbs(w_.x.head(n_)); }

  // Whether constraint j sits at `bound` within tolerance.
  bool AtBound(int j, double value, double bound) const {
    return std::abs(value - bound) <= tol_.primal * SideScale(value, bound, Cx(j));
  }

  bool Feasible(int j) const {
    return !Violated(P_.Dot(j, w_.x), P_.Lower(j), P_.Upper(j), Cx(j), tol_.primal);
  }

  // Appends constraint j at `side` if its normal is independent of the working set; returns
  // whether it was added. O(n^2): one Householder reflector updates Q and one column of R.
  bool Append(int j, signed char side, bool check) {
    const int n = n_, k = w_.k;
    if (k >= n) return false;
    auto u = w_.u.head(n);
    if (j < n_) {
      u = w_.Q.topLeftCorner(n, n).row(j).transpose();
    } else {
      u.noalias() = w_.Q.topLeftCorner(n, n).transpose() * P_.A.row(j - n_).transpose();
    }
    const double sigma = u.tail(n - k).norm();
    if (check && !(sigma > tol_.dep * w_.cnorm[j])) return false;
    if (sigma == 0) return false;
    const double alpha = u[k] > 0 ? -sigma : sigma;
    auto v = w_.v.head(n - k);
    v = u.tail(n - k);
    v[0] -= alpha;
    const double vv = v.squaredNorm();
    if (vv > 0) {
      auto Qz = w_.Q.block(0, k, n, n - k);
      auto t = w_.t.head(n);
      t.noalias() = Qz * v;
      Qz.noalias() -= (2 / vv) * t * v.transpose();
    }
    w_.R.col(k).head(k) = u.head(k);
    w_.R(k, k) = alpha;
    w_.wj[k] = j;
    w_.ws[k] = side;
    w_.in_w[j] = 1;
    ++w_.k;
    return true;
  }

  void Rebuild() {
    const int k = w_.k;
    w_.k = 0;
    w_.Q.topLeftCorner(n_, n_).setIdentity();
    for (int i = 0; i < k; ++i) {
      w_.in_w[w_.wj[i]] = 0;
    }
    int kept = 0;
    for (int i = 0; i < k; ++i) {
      // Entries were independent; keep them in order (Append refills wj/ws at position kept).
      const int j = w_.wj[i];
      const signed char s = w_.ws[i];
      if (Append(j, s, false)) ++kept;
    }
    (void)kept;
  }

  void Drop(int pos) {
    for (int i = pos; i + 1 < w_.k; ++i) {
      w_.wj[i] = w_.wj[i + 1];
      w_.ws[i] = w_.ws[i + 1];
    }
    // Clear membership of the dropped constraint before rebuilding.
    --w_.k;
    Rebuild();
  }

  // Adds every constraint active at x (within tolerance) whose normal is independent; equality
  // constraints first, then the candidates listed, then bounds, then rows.
  void AddActive(const int* first_j, const signed char* first_s, int count) {
    auto try_add = [&](int j, signed char hint) {
      if (w_.in_w[j]) return;
      const double lo = P_.Lower(j), hi = P_.Upper(j);
      const double value = P_.Dot(j, w_.x);
      signed char side;
      if (lo == hi) {
        if (!AtBound(j, value, lo)) return;
        side = kEq;
      } else if (std::isfinite(lo) && AtBound(j, value, lo) && hint <= 0) {
        side = kLo;
      } else if (std::isfinite(hi) && AtBound(j, value, hi) && hint >= 0) {
        side = kHi;
      } else {
        return;
      }
      if (Append(j, side, true) && j < n_) w_.x[j] = side == kHi ? hi : lo;
    };
    for (int j = 0; j < nc_; ++j) {
      if (P_.Lower(j) == P_.Upper(j)) try_add(j, 0);
    }
    for (int i = 0; i < count; ++i) {
      if (first_j[i] < nc_) try_add(first_j[i], first_s[i]);
    }
    for (int j = 0; j < nc_; ++j) try_add(j, 0);
  }

  // Minimiser on the affine set of the current working set: its minimum-norm point plus the
  // minimum-norm Newton step on the null space. Returns ComputeStep's mode; when it is not 0
  // (no minimiser on the set, or indefinite) x is left at the minimum-norm point.
  int MinimiseOnWorkingSet() {
    const int n = n_, k = w_.k;
    auto x = w_.x.head(n);
    // Particular solution of A_W x = b_W: A_W = R^T Q1^T, so x = Q1 R^-T b.
    auto t = w_.t.head(k);
    for (int i = 0; i < k; ++i) {
      const int j = w_.wj[i];
      t[i] = w_.ws[i] == kHi ? P_.Upper(j) : P_.Lower(j);
    }
    for (int i = 0; i < k; ++i) {
      double s = t[i];
      for (int l = 0; l < i; ++l) s -= w_.R(l, i) * t[l];
      t[i] = s / w_.R(i, i);
    }
    x.noalias() = w_.Q.topLeftCorner(n, k) * t;
    const int mode = ComputeStep(nullptr);
    if (mode == 0) x += w_.p.head(n);
    for (int i = 0; i < k; ++i) {
      const int j = w_.wj[i];
      if (j < n_) x[j] = w_.ws[i] == kHi ? P_.Upper(j) : P_.Lower(j);
    }
    return mode;
  }

  // p = step on the null space of the working set. Returns +1 for a zero-curvature descent
  // direction, 0 for a Newton step, -1 if the reduced Hessian is indefinite.
  int ComputeStep(double* min_eig) {
    const int n = n_, k = w_.k, r = n - k;
    auto grad = w_.grad.head(n);
    grad.noalias() = P_.H * w_.x.head(n);
    hx_max_ = MaxAbs(grad);
    grad += P_.g;
    auto p = w_.p.head(n);
    reduced_gradient_ = 0;
    if (r == 0) {
      p.setZero();
      return 0;
    }
    auto Z = w_.Q.block(0, k, n, r);
    auto HZ = w_.HZ.topLeftCorner(n, r);
    HZ.noalias() = P_.H * Z;
    auto Hr = w_.Hr.topLeftCorner(r, r);
    Hr.noalias() = Z.transpose() * HZ;
    auto gr = w_.u.head(r);
    gr.noalias() = Z.transpose() * grad;
    JacobiEigen(w_.Hr, r, w_.V, w_.lam);
    auto V = w_.V.topLeftCorner(r, r);
    auto wv = w_.w.head(r);
    wv.noalias() = V.transpose() * gr;
    double null2 = 0, range2 = 0, lmin = kInf;
    for (int i = 0; i < r; ++i) {
      lmin = std::min(lmin, w_.lam[i]);
      (w_.lam[i] <= tol_.rank ? null2 : range2) += wv[i] * wv[i];
    }
    reduced_gradient_ = std::sqrt(range2);
    if (min_eig) *min_eig = lmin;
    if (lmin < -tol_.neg) return -1;
    const bool zero_curvature = std::sqrt(null2) > DualTol();
    for (int i = 0; i < r; ++i) {
      if (w_.lam[i] <= tol_.rank) {
        wv[i] = zero_curvature ? -wv[i] : 0.0;
      } else {
        wv[i] = zero_curvature ? 0.0 : -wv[i] / w_.lam[i];
      }
    }
    auto y = w_.t.head(r);
    y.noalias() = V * wv;
    p.noalias() = Z * y;
    return zero_curvature ? 1 : 0;
  }

  // Puts x back on the working set's values (rows drift by rounding along long steps):
  // x += Q1 R^-T (b_W - A_W x), the minimum-norm correction; bounds are then exact again.
  void Resettle() {
    const int n = n_, k = w_.k;
    if (k == 0) return;
    auto x = w_.x.head(n);
    auto t = w_.t.head(k);
    bool any = false;
    for (int i = 0; i < k; ++i) {
      const int j = w_.wj[i];
      t[i] = (w_.ws[i] == kHi ? P_.Upper(j) : P_.Lower(j)) - P_.Dot(j, w_.x);
      any = any || (j >= n_ && t[i] != 0);
    }
    if (!any) return;
    for (int i = 0; i < k; ++i) {
      double s = t[i];
      for (int l = 0; l < i; ++l) s -= w_.R(l, i) * t[l];
      t[i] = s / w_.R(i, i);
    }
    auto dx = w_.v.head(n);
    dx.noalias() = w_.Q.topLeftCorner(n, k) * t;
    x += dx;
    for (int i = 0; i < k; ++i) {
      const int j = w_.wj[i];
      if (j < n_) x[j] = w_.ws[i] == kHi ? P_.Upper(j) : P_.Lower(j);
    }
  }

  // Multipliers of the working set: A_W^T mu = grad (exact up to the reduced gradient).
  void Multipliers() {
    const int n = n_, k = w_.k;
    auto grad = w_.grad.head(n);
    grad.noalias() = P_.H * w_.x.head(n);
    hx_max_ = MaxAbs(grad);
    grad += P_.g;
    auto mu = w_.mu.head(k);
    mu.noalias() = w_.Q.topLeftCorner(n, k).transpose() * grad;
    for (int i = k - 1; i >= 0; --i) {
      double s = mu[i];
      for (int l = i + 1; l < k; ++l) s -= w_.R(i, l) * mu[l];
      mu[i] = s / w_.R(i, i);
    }
  }

  // Iterates from a feasible x and an independent working set active at x. `minimised`: x was
  // just moved to the minimiser on the working set (one Newton step already taken).
  QpStatus Run(int max_iterations, int* iterations, bool minimised, std::string* detail) {
    const int n = n_;
    auto x = w_.x.head(n);
    auto p = w_.p.head(n);
    int dropped = -1;
    signed char dropped_side = 0;
    // Consecutive unblocked Newton steps on the same working set: one lands on the minimiser up
    // to rounding; a few more refine it when the reduced Hessian is ill-conditioned.
    int full_steps = minimised ? 1 : 0;
    // Each working-set change is followed by at most 3 Newton steps before the next change.
    const long long passes = 5LL * max_iterations + 16;
    for (long long guard = 0; guard < passes; ++guard) {
      double lmin = 0;
      const int mode = ComputeStep(&lmin);
      if (mode < 0) {
        if (detail) {
          std::ostringstream os;
          os << "hessian is not positive semidefinite (reduced eigenvalue " << lmin << ")";
          *detail = os.str();
        }
        return QpStatus::kInvalidProblem;
      }
      const double xscale = 1 + MaxAbs(x);
      // Stationary on the working set: the Newton step is negligible, or it was taken and left
      // a reduced gradient at the tolerance (or three refinements did not do better).
      if (mode == 0 && (MaxAbs(p) <= 1e-15 * xscale || full_steps >= 3 ||
                        (full_steps >= 1 && reduced_gradient_ <= DualTol()))) {
        Multipliers();
        const bool bland = *iterations >= 2 * nc_ + 10;
        int drop = -1;
        double worst = 0;
        const double dtol = DualTol();
        for (int i = 0; i < w_.k; ++i) {
          const double m = w_.mu[i] * w_.cnorm[w_.wj[i]];
          const double viol = w_.ws[i] == kLo ? -m : (w_.ws[i] == kHi ? m : 0.0);
          if (viol > dtol) {
            if (bland) {
              if (drop < 0 || w_.wj[i] < w_.wj[drop]) drop = i;
            } else if (viol > worst) {
              worst = viol;
              drop = i;
            }
          }
        }
        if (drop < 0) return QpStatus::kOptimal;
        if (*iterations >= max_iterations) return QpStatus::kMaxIterations;
        dropped = w_.wj[drop];
        dropped_side = w_.ws[drop];
        w_.in_w[dropped] = 0;
        Drop(drop);
        ++*iterations;
        full_steps = 0;
        continue;
      }
      // Ratio test.
      const double pnorm = p.norm();
      double alpha = mode == 1 ? kInf : 1.0;
      int block = -1;
      signed char block_side = 0;
      for (int j = 0; j < nc_; ++j) {
        if (w_.in_w[j]) continue;
        const double cp = P_.Dot(j, w_.p);
        if (!(std::abs(cp) > tol_.dep * w_.cnorm[j] * pnorm)) continue;
        const double lo = P_.Lower(j), hi = P_.Upper(j);
        double a;
        signed char side;
        if (cp < 0) {
          if (!std::isfinite(lo) || (j == dropped && dropped_side == kLo)) continue;
          a = (lo - P_.Dot(j, w_.x)) / cp;
          side = lo == hi ? kEq : kLo;
        } else {
          if (!std::isfinite(hi) || (j == dropped && dropped_side == kHi)) continue;
          a = (hi - P_.Dot(j, w_.x)) / cp;
          side = lo == hi ? kEq : kHi;
        }
        a = std::max(a, 0.0);
        if (a < alpha) {
          alpha = a;
          block = j;
          block_side = side;
        }
      }
      dropped = -1;
      if (block < 0 && mode == 1) return QpStatus::kUnbounded;
      x += alpha * p;
      if (block >= 0) {
        if (*iterations >= max_iterations) return QpStatus::kMaxIterations;
        if (Append(block, block_side, false) && block < n_) {
          x[block] = block_side == kHi ? hi_of(block) : lo_of(block);
        }
        ++*iterations;
        full_steps = 0;
      } else {
        ++full_steps;
      }
      Resettle();
    }
    if (detail) *detail = "active-set loop did not settle (numerical stall)";
    return QpStatus::kMaxIterations;
  }

  // Multipliers and reduced gradients are compared with the size of the gradient terms.
  double DualTol() const {
    const double xmax = n_ > 0 ? w_.x.head(n_).cwiseAbs().maxCoeff() : 0.0;
    // Relative to the gradient's terms, floored at the rounding error of H x.
    return std::max(tol_.dual * std::max(tol_.gmax, hx_max_),
                    64 * kEps * n_ * tol_.hmax * xmax);
  }

 private:
  double lo_of(int j) const { return P_.Lower(j); }
  double hi_of(int j) const { return P_.Upper(j); }

  const View& P_;
  QpSolver::Workspace& w_;
  double reduced_gradient_ = 0;
  double hx_max_ = 0;  // |H x|_inf at the last gradient evaluation  // |Z^T grad| on the positive-curvature part, last ComputeStep
  Tolerances tol_;
  int n_, nc_;
};

}  // namespace

QpSolver::QpSolver() : ws_(std::make_unique<Workspace>()) {}
QpSolver::~QpSolver() = default;
QpSolver::QpSolver(const QpSolver& other) : ws_(std::make_unique<Workspace>(*other.ws_)) {}
QpSolver& QpSolver::operator=(const QpSolver& other) {
  if (this != &other) ws_ = std::make_unique<Workspace>(*other.ws_);
  return *this;
}
QpSolver::QpSolver(QpSolver&&) noexcept = default;
QpSolver& QpSolver::operator=(QpSolver&&) noexcept = default;

void QpSolver::ResetWarmStart() {
  if (!ws_) ws_ = std::make_unique<Workspace>();
  ws_->has_prev = false;
}

QpResult QpSolver::Solve(const QpProblem& problem, const QpOptions& options) {
  QpResult result;
  Solve(problem, options, &result);
  return result;
}

namespace {

template <typename... T>
std::string Cat(const T&... parts) {
  std::ostringstream os;
  (os << ... << parts);
  return os.str();
}

// An empty string when the problem is well formed; otherwise what is wrong with it.
std::string Validate(const QpProblem& q) {
  const Eigen::Index n = q.gradient.size();
  const Eigen::Index m = q.rows.rows();
  if (q.hessian.rows() != n || q.hessian.cols() != n) {
    return Cat("hessian is ", q.hessian.rows(), " x ", q.hessian.cols(), ", expected ", n, " x ",
               n, " (the size of gradient)");
  }
  if (q.lower.size() != n) return Cat("lower has size ", q.lower.size(), ", expected ", n);
  if (q.upper.size() != n) return Cat("upper has size ", q.upper.size(), ", expected ", n);
  if (m > 0 && q.rows.cols() != n) {
    return Cat("rows is ", m, " x ", q.rows.cols(), ", expected ", m, " x ", n);
  }
  if (q.row_lower.size() != m) {
    return Cat("row_lower has size ", q.row_lower.size(), ", expected ", m, " (rows of rows)");
  }
  if (q.row_upper.size() != m) {
    return Cat("row_upper has size ", q.row_upper.size(), ", expected ", m, " (rows of rows)");
  }
  for (Eigen::Index c = 0; c < n; ++c) {
    for (Eigen::Index r = c; r < n; ++r) {  // the lower triangle is what is read
      if (!std::isfinite(q.hessian(r, c))) {
        return Cat("hessian(", r, ", ", c, ") = ", q.hessian(r, c), " is not finite");
      }
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(q.gradient[i])) {
      return Cat("gradient[", i, "] = ", q.gradient[i], " is not finite");
    }
  }
  for (Eigen::Index c = 0; c < q.rows.cols(); ++c) {
    for (Eigen::Index r = 0; r < m; ++r) {
      if (!std::isfinite(q.rows(r, c))) {
        return Cat("rows(", r, ", ", c, ") = ", q.rows(r, c), " is not finite");
      }
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const double lo = q.lower[i], hi = q.upper[i];
    if (std::isnan(lo)) return Cat("lower[", i, "] is NaN");
    if (std::isnan(hi)) return Cat("upper[", i, "] is NaN");
    if (lo > hi) return Cat("lower[", i, "] = ", lo, " > upper[", i, "] = ", hi);
    if (lo == kInf) return Cat("lower[", i, "] = +inf: no finite value fits");
    if (hi == -kInf) return Cat("upper[", i, "] = -inf: no finite value fits");
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    const double lo = q.row_lower[i], hi = q.row_upper[i];
    if (std::isnan(lo)) return Cat("row_lower[", i, "] is NaN");
    if (std::isnan(hi)) return Cat("row_upper[", i, "] is NaN");
    if (lo == kInf) return Cat("row_lower[", i, "] = +inf: no finite value fits");
    if (hi == -kInf) return Cat("row_upper[", i, "] = -inf: no finite value fits");
  }
  return {};
}

double RowViolation(double value, double lo, double hi) {
  return std::max({0.0, lo - value, value - hi});
}

}  // namespace

void QpSolver::Solve(const QpProblem& problem, const QpOptions& options, QpResult* out) {
  const auto start = std::chrono::steady_clock::now();
  if (!ws_) ws_ = std::make_unique<Workspace>();  // a moved-from solver
  QpResult& res = *out;
  res.detail.clear();
  res.iterations = 0;
  res.warm_started = false;
  res.max_violation = 0;
  res.objective = 0;
  const auto finish = [&] {
    res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  std::string error = Validate(problem);
  const int n = static_cast<int>(problem.gradient.size());
  const int m = error.empty() ? static_cast<int>(problem.rows.rows()) : 0;
  if (!error.empty() || options.max_iterations < 0 || !(options.tolerance >= 0)) {
    if (error.empty()) {
      error = options.max_iterations < 0
                  ? Cat("options.max_iterations = ", options.max_iterations, " must be >= 0")
                  : Cat("options.tolerance = ", options.tolerance, " must be >= 0");
    }
    res.status = QpStatus::kInvalidProblem;
    res.detail = std::move(error);
    res.x.setZero(n);
    res.bound_multipliers.setZero(n);
    res.row_multipliers.setZero(problem.rows.rows());
    res.bound_active.assign(n, QpActive::kInactive);
    res.row_active.assign(problem.rows.rows(), QpActive::kInactive);
    ws_->has_prev = false;
    finish();
    return;
  }
  Workspace& w = *ws_;
  w.Reserve(n, m);

  // Symmetric Hessian from its lower triangle.
  auto H = w.H.topLeftCorner(n, n);
  H.triangularView<Eigen::Lower>() = problem.hessian.triangularView<Eigen::Lower>();
  H.triangularView<Eigen::StrictlyUpper>() = H.transpose().triangularView<Eigen::StrictlyUpper>();

  const double hmax = MaxAbs(H);
  const double rel = std::max(options.tolerance, 4 * kEps);
  Tolerances tol;
  tol.primal = std::max(rel, 16 * kEps);
  tol.dual = std::max(100 * rel, 1e-12);
  tol.dep = 1e-11;
  tol.gmax = MaxAbs(problem.gradient);
  tol.hmax = hmax;
  tol.rank = 1e-11 * hmax * std::max(1, n);
  tol.neg = 1e-9 * std::max(hmax, 1e-300) * std::max(1, n);

  const Eigen::Ref<const Eigen::MatrixXd> A =
      m > 0 ? Eigen::Ref<const Eigen::MatrixXd>(problem.rows)
            : Eigen::Ref<const Eigen::MatrixXd>(w.empty_rows.leftCols(n));

  // Start point: the box projection of the previous solution (warm) or of 0.
  auto x = w.x.head(n);
  const bool warm = options.warm_start && w.has_prev && w.prev_n == n && w.prev_m == m;
  // Clamped start.
  for (int i = 0; i < n; ++i) {
    double v = warm ? w.x[i] : 0.0;
    x[i] = std::clamp(v, problem.lower[i], problem.upper[i]);
  }

  QpStatus status = QpStatus::kOptimal;
  int iterations = 0;
  bool relaxed = false;
  bool have_start = false;

  // Warm start: the minimiser on the previous working set, if it is feasible.
  if (warm) {
    View P{n, m, H, problem.gradient, problem.lower, problem.upper, A, problem.row_lower,
           problem.row_upper};
    ActiveSet core(P, w, tol);
    const int kp = static_cast<int>(w.prev_j.size());
    for (int i = 0; i < kp; ++i) {
      const int j = w.prev_j[i];
      const signed char s = w.prev_s[i];
      const double lo = P.Lower(j), hi = P.Upper(j);
      const signed char side = lo == hi ? static_cast<signed char>(kEq) : s;
      if (side == kEq && lo != hi) continue;  // was an equality, no longer is
      if ((side == kLo || side == kEq) && !std::isfinite(lo)) continue;
      if (side == kHi && !std::isfinite(hi)) continue;
      core.Append(j, side, true);
    }
    const int mode = core.MinimiseOnWorkingSet();
    bool feasible = mode >= 0 && x.allFinite();
    for (int j = 0; j < n + m && feasible; ++j) feasible = core.Feasible(j);
    if (feasible) {
      res.warm_started = true;
      have_start = true;
      status = core.Run(options.max_iterations, &iterations, mode == 0, &res.detail);
    } else {
      if (!x.allFinite()) x.setZero();
      for (int i = 0; i < n; ++i) x[i] = std::clamp(x[i], problem.lower[i], problem.upper[i]);
    }
  }

  if (!have_start) {
    // Phase 1 if a row is violated at the start: min 1/2 sum_e (a_e x - y_e)^2 over
    // lower <= x <= upper, y_e in the row windows (a crossed row, row_lower > row_upper, counts
    // its two sides as two entries). Bound-constrained, feasible from (x, clamp(A x)).
    bool violated = false;
    for (int i = 0; i < m; ++i) {
      const double value = A.row(i).dot(x);
      const double lo = problem.row_lower[i], hi = problem.row_upper[i];
      if (lo > hi || Violated(value, lo, hi, A.row(i).norm() * MaxAbs(x), tol.primal)) {
        violated = true;
      }
    }
    if (violated) {
      int ne = 0;
      for (int i = 0; i < m; ++i) {
        w.prow[ne++] = i;
        if (problem.row_lower[i] > problem.row_upper[i]) w.prow[ne++] = i;
      }
      const int n1 = n + ne;
      double phase1_tol = 0;
      auto H1 = w.H1.topLeftCorner(n1, n1);
      H1.setZero();
      auto lo1 = w.lo1.head(n1);
      auto hi1 = w.hi1.head(n1);
      lo1.head(n) = problem.lower;
      hi1.head(n) = problem.upper;
      auto g1 = w.g1.head(n1);
      g1.setZero();
      for (int e = 0; e < ne; ++e) {
        const int i = w.prow[e];
        const double lo = problem.row_lower[i], hi = problem.row_upper[i];
        const bool crossed = lo > hi;
        const bool second = crossed && e > 0 && w.prow[e - 1] == i;
        if (crossed) {
          lo1[n + e] = second ? lo : -kInf;
          hi1[n + e] = second ? kInf : hi;
        } else {
          lo1[n + e] = lo;
          hi1[n + e] = hi;
        }
        H1.topLeftCorner(n, n).noalias() += A.row(i).transpose() * A.row(i);
        H1.block(0, n + e, n, 1) = -A.row(i).transpose();
        H1.block(n + e, 0, 1, n) = -A.row(i);
        H1(n + e, n + e) = 1;
      }
      Tolerances tol1 = tol;
      const double h1max = MaxAbs(H1);
      tol1.gmax = 0;
      tol1.hmax = h1max;
      // The phase-1 gradient with respect to y is the row residual itself: its multipliers and
      // reduced gradient are held to the primal tolerance, so that "least violation > 0" is
      // decided at the precision rows are checked with.
      tol1.dual = tol.primal;
      tol1.rank = 1e-11 * h1max * n1;
      tol1.neg = 1e-9 * std::max(h1max, 1e-300) * n1;
      View P1{n1, 0, H1, g1, lo1, hi1, w.empty_rows.leftCols(n1), w.empty_vec, w.empty_vec};
      for (int e = 0; e < ne; ++e) {
        w.x[n + e] = std::clamp(A.row(w.prow[e]).dot(x), lo1[n + e], hi1[n + e]);
      }
      {
        ActiveSet core1(P1, w, tol1);
        core1.AddActive(nullptr, nullptr, 0);
        const QpStatus s1 = core1.Run(options.max_iterations, &iterations, false, &res.detail);
        if (s1 == QpStatus::kMaxIterations) status = s1;
        phase1_tol = core1.DualTol();
      }
      // Row windows for phase 2: violated and crossed rows become equalities at their value.
      auto al2 = w.al2.head(m);
      auto au2 = w.au2.head(m);
      for (int i = 0; i < m; ++i) {
        const double value = A.row(i).dot(x);
        const double lo = problem.row_lower[i], hi = problem.row_upper[i];
        // Violations below what phase 1 resolves (its multiplier tolerance) are not significant.
        const bool significant =
            Violated(value, lo, hi, A.row(i).norm() * MaxAbs(x), tol.primal, phase1_tol);
        if (lo > hi || significant) {
          al2[i] = au2[i] = value;
          relaxed = relaxed || significant;
        } else {
          al2[i] = lo;
          au2[i] = hi;
        }
      }
    }
    if (status != QpStatus::kMaxIterations) {
      const Eigen::Ref<const Eigen::VectorXd> al =
          relaxed || violated ? Eigen::Ref<const Eigen::VectorXd>(w.al2.head(m))
                              : Eigen::Ref<const Eigen::VectorXd>(problem.row_lower);
      const Eigen::Ref<const Eigen::VectorXd> au =
          relaxed || violated ? Eigen::Ref<const Eigen::VectorXd>(w.au2.head(m))
                              : Eigen::Ref<const Eigen::VectorXd>(problem.row_upper);
      View P{n, m, H, problem.gradient, problem.lower, problem.upper, A, al, au};
      ActiveSet core(P, w, tol);
      if (warm) {
        core.AddActive(w.prev_j.data(), w.prev_s.data(), static_cast<int>(w.prev_j.size()));
      } else {
        core.AddActive(nullptr, nullptr, 0);
      }
      status = core.Run(options.max_iterations, &iterations, false, &res.detail);
    }
  }

  // Results.
  res.status = status;
  if (status == QpStatus::kOptimal && relaxed) res.status = QpStatus::kInfeasibleRelaxed;
  res.iterations = iterations;
  if (status == QpStatus::kInvalidProblem) x.setZero();  // an indefinite H met on the way
  res.x = x;
  res.bound_multipliers.setZero(n);
  res.row_multipliers.setZero(m);
  res.bound_active.assign(n, QpActive::kInactive);
  res.row_active.assign(m, QpActive::kInactive);
  const bool have_mu = status == QpStatus::kOptimal;
  for (int i = 0; i < w.k; ++i) {
    const int j = w.wj[i];
    const double mu = have_mu ? w.mu[i] : 0.0;
    const QpActive a = w.ws[i] == kLo   ? QpActive::kLower
                       : w.ws[i] == kHi ? QpActive::kUpper
                       : (mu >= 0 ? QpActive::kLower : QpActive::kUpper);
    if (j < n) {
      res.bound_multipliers[j] = mu;
      res.bound_active[j] = a;
    } else {
      res.row_multipliers[j - n] = mu;
      res.row_active[j - n] = a;
    }
  }
  w.grad.head(n).noalias() = H * x;
  res.objective = 0.5 * x.dot(w.grad.head(n)) + problem.gradient.dot(x);
  double viol = 0;
  for (int i = 0; i < m; ++i) {
    const double value = A.row(i).dot(x);
    const double lo = problem.row_lower[i], hi = problem.row_upper[i];
    viol = std::max(viol, lo > hi ? std::max(lo - value, value - hi) : RowViolation(value, lo, hi));
  }
  res.max_violation = viol;
  if (status == QpStatus::kInvalidProblem) {
    w.has_prev = false;
  } else {
    w.has_prev = true;
    w.prev_n = n;
    w.prev_m = m;
    w.prev_j.assign(w.wj.begin(), w.wj.begin() + w.k);
    w.prev_s.assign(w.ws.begin(), w.ws.begin() + w.k);
  }
  finish();
}

double KktResidual(const QpProblem& q, const QpResult& r) {
  const Eigen::Index n = q.gradient.size(), m = q.rows.rows();
  if (r.x.size() != n || r.bound_multipliers.size() != n || r.row_multipliers.size() != m ||
      q.hessian.rows() != n || q.hessian.cols() != n || (m > 0 && q.rows.cols() != n)) {
    return kInf;
  }
  Eigen::MatrixXd H = q.hessian.selfadjointView<Eigen::Lower>();
  const Eigen::VectorXd& x = r.x;
  const Eigen::VectorXd Hx = H * x;
  Eigen::VectorXd ATmu = Eigen::VectorXd::Zero(n);
  if (m > 0) ATmu = q.rows.transpose() * r.row_multipliers;
  const Eigen::VectorXd stat = Hx + q.gradient - ATmu - r.bound_multipliers;
  double ds = std::max({MaxAbs(q.gradient), MaxAbs(Hx), MaxAbs(ATmu),
                        MaxAbs(r.bound_multipliers)});
  if (!(ds > 0)) ds = 1;
  // Net of the rounding error of evaluating it, 64 eps n (|H| |x| + |A|^T |mu_r| + |g|), which
  // dominates for an ill-conditioned H with a large x (cancellation in H x).
  Eigen::VectorXd mag = H.cwiseAbs() * x.cwiseAbs() + q.gradient.cwiseAbs();
  if (m > 0) mag += q.rows.cwiseAbs().transpose() * r.row_multipliers.cwiseAbs();
  const double floor = 64 * kEps * static_cast<double>(std::max<Eigen::Index>(n, 1)) * MaxAbs(mag);
  double res = std::max(0.0, MaxAbs(stat) - floor) / ds;
  if (n == 0) res = 0;
  const double xs = n > 0 ? x.cwiseAbs().maxCoeff() : 0.0;
  const bool relaxed = r.status == QpStatus::kInfeasibleRelaxed;
  auto check = [&](double value, double lo, double hi, double mu, double cnorm, bool is_row) {
    const double cx = cnorm * xs;
    const double viol = lo > hi ? std::max(lo - value, value - hi) : RowViolation(value, lo, hi);
    if (is_row && relaxed && viol > 0) return;  // relaxed row: equality at its value
    if (value < lo) res = std::max(res, (lo - value) / SideScale(value, lo, cx));
    if (value > hi) res = std::max(res, (value - hi) / SideScale(value, hi, cx));
    // Complementarity: a multiplier that is not negligible needs its constraint active; a
    // multiplier on an infinite side is a wrong dual sign.
    const double md = std::abs(mu) * cnorm / ds;
    if (mu > 0) {
      res = std::max(res, std::isfinite(lo)
                              ? std::min(md, std::abs(value - lo) / SideScale(value, lo, cx))
                              : md);
    } else if (mu < 0) {
      res = std::max(res, std::isfinite(hi)
                              ? std::min(md, std::abs(hi - value) / SideScale(value, hi, cx))
                              : md);
    }
  };
  for (Eigen::Index i = 0; i < n; ++i) {
    check(x[i], q.lower[i], q.upper[i], r.bound_multipliers[i], 1.0, false);
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    check(q.rows.row(i).dot(x), q.row_lower[i], q.row_upper[i], r.row_multipliers[i],
          q.rows.row(i).norm(), true);
  }
  return res;
}

}  // namespace pliant::inverse

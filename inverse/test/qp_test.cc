// The dense QP solver against independent answers: brute-force enumeration of active sets,
// NLopt's SLSQP, analytic optima, and the KKT conditions.
#include "pliant/inverse/qp.h"

#include <gtest/gtest.h>
#include <nlopt.h>

#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <vector>

// Counts heap allocations, for the steady-state no-allocation test.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
// GCC flags free() in a replaced operator delete as mismatched once inlined; the pair is
// consistent (both malloc/free), so the warning is silenced for these definitions only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
[[gnu::noinline]] void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  ++g_allocations;
  return std::malloc(size ? size : 1);
}
// Every unaligned form is replaced, so that none pairs the runtime's allocator with free()
// (AddressSanitizer reports such a pair, e.g. from a library's nothrow new at exit).
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new[](std::size_t size, const std::nothrow_t& t) noexcept {
  return operator new(size, t);
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace pliant::inverse {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double Objective(const QpProblem& q, const Eigen::VectorXd& x) {
  const Eigen::MatrixXd H = q.hessian.selfadjointView<Eigen::Lower>();
  return 0.5 * x.dot(H * x) + q.gradient.dot(x);
}

// Largest violation of bounds and rows at x.
double Infeasibility(const QpProblem& q, const Eigen::VectorXd& x) {
  double v = 0;
  for (int i = 0; i < x.size(); ++i) v = std::max({v, q.lower[i] - x[i], x[i] - q.upper[i]});
  for (int i = 0; i < q.rows.rows(); ++i) {
    const double a = q.rows.row(i).dot(x);
    v = std::max({v, q.row_lower[i] - a, a - q.row_upper[i]});
  }
  return v;
}

// Brute force: every assignment of each constraint to {inactive, at lower, at upper}; each
// equality-constrained QP solved by its KKT system in the least-squares (minimum-norm) sense,
// kept when consistent and feasible. The best objective over all assignments is the optimum
// (some optimum is a vertex of the optimal set modulo its lineality, and there the KKT system
// of its active set determines it). Returns +inf if nothing is feasible.
struct Brute {
  double objective = kInf;
  Eigen::VectorXd x;
};
Brute BruteForce(const QpProblem& q) {
  const int n = static_cast<int>(q.gradient.size()), m = static_cast<int>(q.rows.rows());
  const int nc = n + m;
  const Eigen::MatrixXd H = q.hessian.selfadjointView<Eigen::Lower>();
  auto normal = [&](int j) -> Eigen::VectorXd {
    if (j < n) return Eigen::VectorXd::Unit(n, j);
    return q.rows.row(j - n).transpose();
  };
  auto lo = [&](int j) { return j < n ? q.lower[j] : q.row_lower[j - n]; };
  auto hi = [&](int j) { return j < n ? q.upper[j] : q.row_upper[j - n]; };
  Brute best;
  std::vector<int> state(nc, 0);
  const double scale = 1 + H.cwiseAbs().maxCoeff() + q.gradient.cwiseAbs().maxCoeff();
  for (;;) {
    std::vector<int> act;
    bool ok = true;
    for (int j = 0; j < nc; ++j) {
      if (state[j] == 1 && !std::isfinite(lo(j))) ok = false;
      if (state[j] == 2 && !std::isfinite(hi(j))) ok = false;
      if (state[j] == 2 && lo(j) == hi(j)) ok = false;  // same as state 1
      if (state[j]) act.push_back(j);
    }
    if (ok && static_cast<int>(act.size()) <= nc) {
      const int k = static_cast<int>(act.size());
      Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + k, n + k);
      Eigen::VectorXd rhs(n + k);
      K.topLeftCorner(n, n) = H;
      rhs.head(n) = -q.gradient;
      for (int i = 0; i < k; ++i) {
        const Eigen::VectorXd c = normal(act[i]);
        K.block(0, n + i, n, 1) = c;
        K.block(n + i, 0, 1, n) = c.transpose();
        rhs[n + i] = state[act[i]] == 1 ? lo(act[i]) : hi(act[i]);
      }
      const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(K);
      const Eigen::VectorXd sol = cod.solve(rhs);
      const double resid = (K * sol - rhs).cwiseAbs().maxCoeff();
      if (resid <= 1e-9 * (scale + rhs.cwiseAbs().maxCoeff())) {
        const Eigen::VectorXd x = sol.head(n);
        if (Infeasibility(q, x) <= 1e-9 * (1 + x.cwiseAbs().maxCoeff())) {
          const double f = Objective(q, x);
          if (f < best.objective) {
            best.objective = f;
            best.x = x;
          }
        }
      }
    }
    int j = 0;
    while (j < nc && state[j] == 2) state[j++] = 0;
    if (j == nc) break;
    ++state[j];
  }
  return best;
}

enum class HessianKind { kPd, kRankDeficient, kZero };

struct RandomSpec {
  int n = 3, m = 2;
  HessianKind hessian = HessianKind::kPd;
  bool all_boxed = false;  // every variable two-sided (then any g is bounded)
};

// A feasible random problem; bounded: PD, or every variable boxed, or g in range(H).
QpProblem RandomProblem(std::mt19937& rng, const RandomSpec& spec) {
  std::normal_distribution<double> N(0, 1);
  std::uniform_real_distribution<double> U(0, 1);
  const int n = spec.n, m = spec.m;
  QpProblem q;
  auto randn = [&](int r, int c) {
    Eigen::MatrixXd a(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) a(i, j) = N(rng);
    return a;
  };
  int rank = n;
  if (spec.hessian == HessianKind::kRankDeficient) rank = std::uniform_int_distribution<>(0, n - 1)(rng);
  if (spec.hessian == HessianKind::kZero) rank = 0;
  const Eigen::MatrixXd B = randn(rank, n);
  q.hessian = B.transpose() * B;
  if (spec.hessian == HessianKind::kPd) q.hessian += 0.05 * Eigen::MatrixXd::Identity(n, n);
  const bool boxed = spec.all_boxed || spec.hessian == HessianKind::kZero;
  q.gradient = spec.hessian == HessianKind::kPd || boxed
                   ? Eigen::VectorXd(3 * randn(n, 1))
                   : Eigen::VectorXd(q.hessian * randn(n, 1));
  const Eigen::VectorXd x_ref = randn(n, 1);
  q.lower.resize(n);
  q.upper.resize(n);
  for (int i = 0; i < n; ++i) {
    const int kind = boxed ? std::uniform_int_distribution<>(0, 5)(rng) % 2 * 4
                           : std::uniform_int_distribution<>(0, 4)(rng);
    const double a = x_ref[i] - U(rng), b = x_ref[i] + U(rng);
    switch (kind) {
      case 0: q.lower[i] = a; q.upper[i] = b; break;
      case 1: q.lower[i] = a; q.upper[i] = kInf; break;
      case 2: q.lower[i] = -kInf; q.upper[i] = b; break;
      case 3: q.lower[i] = -kInf; q.upper[i] = kInf; break;
      default: q.lower[i] = q.upper[i] = x_ref[i]; break;
    }
    if (boxed && kind == 4 && U(rng) < 0.7) {
      q.lower[i] = a;
      q.upper[i] = b;
    }
  }
  q.rows = randn(m, n);
  q.row_lower.resize(m);
  q.row_upper.resize(m);
  const Eigen::VectorXd ax = q.rows * x_ref;
  for (int i = 0; i < m; ++i) {
    const int kind = std::uniform_int_distribution<>(0, 3)(rng);
    const double a = ax[i] - 0.5 * U(rng), b = ax[i] + 0.5 * U(rng);
    q.row_lower[i] = kind == 2 ? -kInf : a;
    q.row_upper[i] = kind == 1 ? kInf : b;
    if (kind == 3 && U(rng) < 0.3) q.row_lower[i] = q.row_upper[i] = ax[i];
  }
  return q;
}

RandomSpec RandomSpecFor(std::mt19937& rng, int max_n, int max_m) {
  RandomSpec s;
  s.n = std::uniform_int_distribution<>(1, max_n)(rng);
  s.m = std::uniform_int_distribution<>(0, max_m)(rng);
  const int h = std::uniform_int_distribution<>(0, 9)(rng);
  s.hessian = h < 5 ? HessianKind::kPd : (h < 9 ? HessianKind::kRankDeficient : HessianKind::kZero);
  s.all_boxed = std::uniform_int_distribution<>(0, 1)(rng) == 1;
  return s;
}

TEST(QpTest, StatusNames) {
  EXPECT_EQ(QpStatusName(QpStatus::kOptimal), "optimal");
  EXPECT_EQ(QpStatusName(QpStatus::kInfeasibleRelaxed), "infeasible_relaxed");
  EXPECT_EQ(QpStatusName(QpStatus::kUnbounded), "unbounded");
  EXPECT_EQ(QpStatusName(QpStatus::kMaxIterations), "max_iterations");
  EXPECT_EQ(QpStatusName(QpStatus::kInvalidProblem), "invalid_problem");
}

TEST(QpTest, KktOnThousandsOfRandomProblems) {
  std::mt19937 rng(12345);
  QpSolver solver;
  int count[3] = {0, 0, 0};
  for (int trial = 0; trial < 4000; ++trial) {
    const RandomSpec spec = RandomSpecFor(rng, 8, 8);
    const QpProblem q = RandomProblem(rng, spec);
    QpOptions opt;
    opt.warm_start = false;
    const QpResult r = solver.Solve(q, opt);
    ASSERT_EQ(r.status, QpStatus::kOptimal)
        << "trial " << trial << " n " << spec.n << " m " << spec.m << ": " << r.detail;
    ASSERT_LE(KktResidual(q, r), 1e-9) << "trial " << trial;
    ASSERT_NEAR(r.objective, Objective(q, r.x), 1e-9 * (1 + std::abs(r.objective)));
    ASSERT_EQ(r.max_violation, r.max_violation);
    ++count[static_cast<int>(spec.hessian)];
  }
  EXPECT_GT(count[0], 1000);
  EXPECT_GT(count[1], 1000);
  EXPECT_GT(count[2], 200);
}

// Units vary (forces in N, compliances in m/N or mm/N): H from 1e-6 to 1e6, x from 1e-3 to
// 1e3, with degenerate rows (copies scaled by -2, windows of zero width on one side, fixed
// variables) and larger sizes (n up to 20, m up to 30). Scale-invariant tolerances: KKT to 1e-9
// relative, and a warm re-solve of the same problem in at most one iteration.
TEST(QpTest, KktOnScaledDegenerateAndLargerProblems) {
  std::mt19937 rng(4242);
  std::normal_distribution<double> N(0, 1);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 3000; ++trial) {
    const bool large = trial % 3 == 2;
    const int n = 1 + static_cast<int>(rng() % (large ? 20 : 8));
    const int m = static_cast<int>(rng() % (large ? 31 : 9));
    const double hs = std::pow(10.0, static_cast<int>(rng() % 13) - 6);
    const double xs = std::pow(10.0, static_cast<int>(rng() % 7) - 3);
    const int rank = rng() % 2 ? n : static_cast<int>(rng() % (n + 1));
    const Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(rank, n, [&] { return N(rng); });
    QpProblem q;
    q.hessian = hs * B.transpose() * B;
    const Eigen::VectorXd xr = xs * Eigen::VectorXd::NullaryExpr(n, [&] { return N(rng); });
    const bool boxed = rank < n;  // bounded whatever g
    q.gradient = hs * xs * Eigen::VectorXd::NullaryExpr(n, [&] { return N(rng); });
    q.lower.resize(n);
    q.upper.resize(n);
    for (int i = 0; i < n; ++i) {
      const int k = boxed ? 0 : static_cast<int>(rng() % 4);
      q.lower[i] = k >= 2 ? -kInf : xr[i] - xs * U(rng);
      q.upper[i] = k == 1 || k == 3 ? kInf : xr[i] + xs * U(rng);
      if (rng() % 10 == 0) q.lower[i] = q.upper[i] = xr[i];
    }
    q.rows = Eigen::MatrixXd::NullaryExpr(m, n, [&] { return N(rng); });
    q.row_lower.resize(m);
    q.row_upper.resize(m);
    for (int i = 0; i < m; ++i) {
      if (i > 0 && rng() % 5 == 0) q.rows.row(i) = q.rows.row(i - 1) * (rng() % 2 ? 1.0 : -2.0);
      const double ax = q.rows.row(i).dot(xr);
      const int k = static_cast<int>(rng() % 4);
      q.row_lower[i] = k == 2 ? -kInf : ax - (rng() % 3 == 0 ? 0.0 : xs * U(rng));
      q.row_upper[i] = k == 1 ? kInf : ax + (rng() % 3 == 0 ? 0.0 : xs * U(rng));
    }
    QpSolver solver;
    const QpResult r = solver.Solve(q);
    ASSERT_EQ(r.status, QpStatus::kOptimal)
        << "trial " << trial << " n " << n << " m " << m << " hs " << hs << " xs " << xs
        << " violation " << r.max_violation << " " << r.detail;
    ASSERT_LE(KktResidual(q, r), 1e-9) << "trial " << trial;
    const QpResult again = solver.Solve(q);
    ASSERT_EQ(again.status, QpStatus::kOptimal);
    ASSERT_LE(again.iterations, 1) << "trial " << trial;
    ASSERT_LE(KktResidual(q, again), 1e-9) << "trial " << trial;
  }
}

TEST(QpTest, KktResidualSeesAWrongAnswer) {
  std::mt19937 rng(7);
  QpSolver solver;
  RandomSpec spec;
  spec.n = 4;
  spec.m = 3;
  const QpProblem q = RandomProblem(rng, spec);
  QpResult r = solver.Solve(q);
  ASSERT_LE(KktResidual(q, r), 1e-9);
  QpResult moved = r;
  moved.x[0] += 1e-3;
  EXPECT_GT(KktResidual(q, moved), 1e-6);
  QpResult flipped = r;
  flipped.bound_multipliers *= -1;
  flipped.row_multipliers *= -1;
  if (flipped.bound_multipliers.cwiseAbs().maxCoeff() + flipped.row_multipliers.cwiseAbs().sum() >
      1e-6) {
    EXPECT_GT(KktResidual(q, flipped), 1e-6);
  }
}

TEST(QpTest, ObjectiveEqualsBruteForce) {
  std::mt19937 rng(2024);
  QpSolver solver;
  int pd_checked = 0;
  for (int trial = 0; trial < 800; ++trial) {
    RandomSpec spec = RandomSpecFor(rng, 5, 4);
    if (spec.n + spec.m > 7) spec.m = 7 - spec.n;
    const QpProblem q = RandomProblem(rng, spec);
    const QpResult r = solver.Solve(q);
    ASSERT_EQ(r.status, QpStatus::kOptimal) << trial << ": " << r.detail;
    const Brute b = BruteForce(q);
    ASSERT_TRUE(std::isfinite(b.objective)) << trial;
    ASSERT_NEAR(r.objective, b.objective, 1e-9 * (1 + std::abs(b.objective)))
        << "trial " << trial << " n " << spec.n << " m " << spec.m;
    if (spec.hessian == HessianKind::kPd) {
      ASSERT_LE((r.x - b.x).cwiseAbs().maxCoeff(), 1e-7 * (1 + b.x.cwiseAbs().maxCoeff()));
      ++pd_checked;
    }
  }
  EXPECT_GT(pd_checked, 300);
}

struct NloptData {
  const QpProblem* q;
  int row;
  int side;  // -1: row_lower - a x <= 0, +1: a x - row_upper <= 0
};

double NloptObjective(unsigned n, const double* x, double* grad, void* data) {
  const QpProblem& q = *static_cast<const QpProblem*>(data);
  const Eigen::Map<const Eigen::VectorXd> xv(x, n);
  const Eigen::MatrixXd H = q.hessian.selfadjointView<Eigen::Lower>();
  const Eigen::VectorXd Hx = H * xv;
  if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = Hx + q.gradient;
  return 0.5 * xv.dot(Hx) + q.gradient.dot(xv);
}

double NloptRow(unsigned n, const double* x, double* grad, void* data) {
  const NloptData& d = *static_cast<const NloptData*>(data);
  const Eigen::Map<const Eigen::VectorXd> xv(x, n);
  const Eigen::VectorXd a = d.q->rows.row(d.row).transpose();
  if (grad) Eigen::Map<Eigen::VectorXd>(grad, n) = d.side * a;
  return d.side > 0 ? a.dot(xv) - d.q->row_upper[d.row] : d.q->row_lower[d.row] - a.dot(xv);
}

// SLSQP from a start point; returns the objective (+inf on failure / infeasible result).
double NloptSolve(const QpProblem& q, Eigen::VectorXd x) {
  const int n = static_cast<int>(q.gradient.size());
  nlopt_opt opt = nlopt_create(NLOPT_LD_SLSQP, n);
  std::vector<double> lb(q.lower.data(), q.lower.data() + n), ub(q.upper.data(), q.upper.data() + n);
  nlopt_set_lower_bounds(opt, lb.data());
  nlopt_set_upper_bounds(opt, ub.data());
  nlopt_set_min_objective(opt, NloptObjective, const_cast<QpProblem*>(&q));
  std::vector<NloptData> data;
  data.reserve(2 * q.rows.rows());
  for (int i = 0; i < q.rows.rows(); ++i) {
    if (std::isfinite(q.row_lower[i])) data.push_back({&q, i, -1});
    if (std::isfinite(q.row_upper[i])) data.push_back({&q, i, +1});
  }
  for (NloptData& d : data) nlopt_add_inequality_constraint(opt, NloptRow, &d, 1e-12);
  nlopt_set_xtol_rel(opt, 1e-14);
  nlopt_set_ftol_rel(opt, 1e-15);
  nlopt_set_maxeval(opt, 5000);
  double f = kInf;
  const nlopt_result res = nlopt_optimize(opt, x.data(), &f);
  nlopt_destroy(opt);
  if (res < 0 || Infeasibility(q, x) > 1e-8) return kInf;
  return f;
}

TEST(QpTest, AtLeastAsGoodAsNloptSlsqp) {
  std::mt19937 rng(99);
  QpSolver solver;
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    RandomSpec spec = RandomSpecFor(rng, 8, 8);
    spec.all_boxed = true;  // bounded for SLSQP too
    const QpProblem q = RandomProblem(rng, spec);
    const QpResult r = solver.Solve(q);
    ASSERT_EQ(r.status, QpStatus::kOptimal) << trial;
    // Start SLSQP from a feasible point of ours perturbed into the box, so it can only improve.
    Eigen::VectorXd x0 = r.x;
    for (int i = 0; i < x0.size(); ++i) x0[i] = std::clamp(x0[i] + 0.1, q.lower[i], q.upper[i]);
    const double f = NloptSolve(q, x0);
    if (!std::isfinite(f)) continue;
    ++compared;
    EXPECT_LE(r.objective, f + 1e-8 * (1 + std::abs(f))) << "trial " << trial;
  }
  EXPECT_GT(compared, 200);
}

// The inverse problem of the paper (Sec. III): min 1/2 |W_ea l + d|^2 + eps/2 l^T W_aa l with
// force bounds and stroke rows; a target out of reach gives the least-squares optimum.
QpProblem InverseLike(std::mt19937& rng, int n, int effector_rows, double target_scale,
                      double eps) {
  std::normal_distribution<double> N(0, 1);
  Eigen::MatrixXd Wea(effector_rows, n), G(n, n);
  for (int i = 0; i < effector_rows; ++i)
    for (int j = 0; j < n; ++j) Wea(i, j) = N(rng);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) G(i, j) = N(rng);
  const Eigen::MatrixXd Waa = G * G.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd d(effector_rows), da(n);
  for (int i = 0; i < effector_rows; ++i) d[i] = target_scale * N(rng);
  for (int i = 0; i < n; ++i) da[i] = 0.1 * N(rng);
  QpProblem q;
  q.hessian = Wea.transpose() * Wea + eps * Waa;
  q.gradient = Wea.transpose() * d;
  q.lower = Eigen::VectorXd::Zero(n);
  q.upper = Eigen::VectorXd::Constant(n, 1.0);
  q.rows = Waa;
  q.row_lower = Eigen::VectorXd::Constant(n, -2.0) - da;
  q.row_upper = Eigen::VectorXd::Constant(n, 2.0) - da;
  return q;
}

TEST(QpTest, UnreachableTargetGivesTheLeastSquaresOptimum) {
  std::mt19937 rng(5);
  QpSolver solver;
  int unreachable = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 3 + trial % 2;
    const QpProblem q = InverseLike(rng, n, 3, 20.0, trial % 3 == 0 ? 0.0 : 1e-3);
    const QpResult r = solver.Solve(q);
    ASSERT_EQ(r.status, QpStatus::kOptimal) << r.detail;
    const Brute b = BruteForce(q);
    ASSERT_NEAR(r.objective, b.objective, 1e-9 * (1 + std::abs(b.objective))) << trial;
    ASSERT_LE(KktResidual(q, r), 1e-9);
    // Out of reach: some force at a bound (the unconstrained least squares is not feasible).
    int at_bound = 0;
    for (QpActive a : r.bound_active) at_bound += a != QpActive::kInactive;
    for (QpActive a : r.row_active) at_bound += a != QpActive::kInactive;
    unreachable += at_bound > 0;
  }
  EXPECT_GT(unreachable, 50);
}

TEST(QpTest, SiUnitsAndHugeFiniteBoundsStandingForNone) {
  // Compliances in m/N (1e-3), forces in N with maxForce = 1e30 ("none", as the actuators'
  // default), strokes in m: the checks are relative to the bound at hand, not to 1e30.
  std::mt19937 rng(17);
  QpSolver solver;
  for (int trial = 0; trial < 40; ++trial) {
    QpProblem q = InverseLike(rng, 3 + trial % 2, 3, 2.0, trial % 2 ? 1e-3 : 0.0);
    q.hessian *= 1e-6;  // W_ea in m/N: H in m^2/N^2
    q.gradient *= 1e-6;
    q.rows *= 1e-3;     // W_aa in m/N, strokes in m
    q.row_lower *= 1e-3;
    q.row_upper *= 1e-3;
    for (int i = 0; i < q.upper.size(); ++i) {
      if (i % 2) q.upper[i] = 1e30;
    }
    q.row_lower[0] = -1e30;
    const QpResult r = solver.Solve(q);
    ASSERT_EQ(r.status, QpStatus::kOptimal) << trial << " " << r.detail;
    ASSERT_LE(KktResidual(q, r), 1e-9) << trial;
    ASSERT_LE(r.max_violation, 1e-15) << trial;  // metres: no loosening by the 1e30 bounds
    QpProblem tight = q;
    for (int i = 0; i < tight.upper.size(); ++i) tight.upper[i] = std::min(tight.upper[i], 1e3);
    const Brute b = BruteForce(tight);  // same optimum (forces stay far below 1e3 N)
    ASSERT_NEAR(r.objective, b.objective, 1e-9 * std::abs(b.objective) + 1e-18) << trial;
  }
  // One force, compliance 1e-3 m/N, target 1 mm away, stroke row x 1e-3 <= 0.5 mm: x = 0.5 N.
  QpProblem q;
  q.hessian = Eigen::MatrixXd::Constant(1, 1, 1e-6);
  q.gradient = Eigen::VectorXd::Constant(1, -1e-6);
  q.lower = Eigen::VectorXd::Zero(1);
  q.upper = Eigen::VectorXd::Constant(1, 1e30);
  q.rows = Eigen::MatrixXd::Constant(1, 1, 1e-3);
  q.row_lower = Eigen::VectorXd::Constant(1, -1e30);
  q.row_upper = Eigen::VectorXd::Constant(1, 5e-4);
  const QpResult r = solver.Solve(q);
  ASSERT_EQ(r.status, QpStatus::kOptimal);
  EXPECT_NEAR(r.x[0], 0.5, 1e-14);
  EXPECT_EQ(r.row_active[0], QpActive::kUpper);
  // Stationarity H x + g - a mu = 0: mu = (1e-6 * 0.5 - 1e-6) / 1e-3 < 0 at the upper value.
  EXPECT_NEAR(r.row_multipliers[0], (1e-6 * 0.5 - 1e-6) / 1e-3, 1e-15);
}

TEST(QpTest, SingularHessianAlignedActuators) {
  // Two identical actuator columns: H singular, optimum on a segment; 1-D analytic value.
  // min 1/2 (l0 + l1 - 3)^2, 0 <= l <= 1 -> l0 + l1 = 2 at best, objective 1/2 - 9/2 + ... :
  QpProblem q;
  q.hessian = Eigen::MatrixXd::Ones(2, 2);
  q.gradient = Eigen::VectorXd::Constant(2, -3.0);
  q.lower = Eigen::VectorXd::Zero(2);
  q.upper = Eigen::VectorXd::Ones(2);
  q.rows.resize(0, 2);
  QpSolver solver;
  const QpResult r = solver.Solve(q);
  ASSERT_EQ(r.status, QpStatus::kOptimal);
  EXPECT_NEAR(r.x.sum(), 2.0, 1e-12);
  EXPECT_NEAR(r.objective, 0.5 * 4 - 3 * 2, 1e-12);
  EXPECT_LE(KktResidual(q, r), 1e-12);
  // Interior segment of optima: target 1 -> l0 + l1 = 1, any split; KKT and value.
  q.gradient = Eigen::VectorXd::Constant(2, -1.0);
  const QpResult r2 = solver.Solve(q);
  ASSERT_EQ(r2.status, QpStatus::kOptimal);
  EXPECT_NEAR(r2.x.sum(), 1.0, 1e-12);
  EXPECT_NEAR(r2.objective, -0.5, 1e-12);
  EXPECT_LE(KktResidual(q, r2), 1e-12);
}

TEST(QpTest, InfeasibleConflictingRowsAnalytic) {
  // Rows x0 + x1 >= 3 and x0 + x1 <= 1 conflict: least squared violation at x0 + x1 = 2
  // (violation 1 each); then min 1/2 |x - c|^2 on x0 + x1 = 2 is the projection of c.
  QpProblem q;
  q.hessian = Eigen::MatrixXd::Identity(2, 2);
  const Eigen::Vector2d c(3.0, -0.5);
  q.gradient = -c;
  q.lower = Eigen::VectorXd::Constant(2, -10.0);
  q.upper = Eigen::VectorXd::Constant(2, 10.0);
  q.rows.resize(2, 2);
  q.rows << 1, 1, 1, 1;
  q.row_lower = Eigen::Vector2d(3, -kInf);
  q.row_upper = Eigen::Vector2d(kInf, 1);
  QpSolver solver;
  const QpResult r = solver.Solve(q);
  ASSERT_EQ(r.status, QpStatus::kInfeasibleRelaxed);
  EXPECT_NEAR(r.max_violation, 1.0, 1e-12);
  const Eigen::Vector2d expect = c + (2 - c.sum()) / 2 * Eigen::Vector2d::Ones();
  EXPECT_NEAR((r.x - expect).norm(), 0, 1e-12);
  EXPECT_LE(KktResidual(q, r), 1e-12);
  // The same as one crossed row: row_lower 3 > row_upper 1.
  q.rows.resize(1, 2);
  q.rows << 1, 1;
  q.row_lower = Eigen::VectorXd::Constant(1, 3.0);
  q.row_upper = Eigen::VectorXd::Constant(1, 1.0);
  const QpResult r2 = solver.Solve(q);
  ASSERT_EQ(r2.status, QpStatus::kInfeasibleRelaxed);
  EXPECT_NEAR(r2.max_violation, 1.0, 1e-12);
  EXPECT_NEAR((r2.x - expect).norm(), 0, 1e-12);
}

TEST(QpTest, InfeasibleRowAgainstHardBounds1D) {
  // 0 <= x <= 1 hard, row 2 x >= 5: violation 5 - 2 x is least at x = 1 (3), whatever g.
  QpProblem q;
  q.hessian = Eigen::MatrixXd::Constant(1, 1, 1.0);
  q.gradient = Eigen::VectorXd::Constant(1, 4.0);  // objective alone wants x = -4
  q.lower = Eigen::VectorXd::Zero(1);
  q.upper = Eigen::VectorXd::Ones(1);
  q.rows = Eigen::MatrixXd::Constant(1, 1, 2.0);
  q.row_lower = Eigen::VectorXd::Constant(1, 5.0);
  q.row_upper = Eigen::VectorXd::Constant(1, kInf);
  QpSolver solver;
  const QpResult r = solver.Solve(q);
  ASSERT_EQ(r.status, QpStatus::kInfeasibleRelaxed);
  EXPECT_NEAR(r.x[0], 1.0, 1e-14);
  EXPECT_NEAR(r.max_violation, 3.0, 1e-13);
  // Held by the bound or by the row made an equality at its least violation (dependent on it).
  EXPECT_TRUE(r.bound_active[0] == QpActive::kUpper || r.row_active[0] != QpActive::kInactive);
  EXPECT_LE(KktResidual(q, r), 1e-12);
}

// Minimum of sum_i dist(a_i x, window_i)^2 over the box by brute force on the (x, y) problem.
double BruteMinViolation(const QpProblem& q, Eigen::VectorXd* residual) {
  const int n = static_cast<int>(q.gradient.size()), m = static_cast<int>(q.rows.rows());
  QpProblem p;
  p.hessian = Eigen::MatrixXd::Zero(n + m, n + m);
  p.hessian.topLeftCorner(n, n) = q.rows.transpose() * q.rows;
  p.hessian.topRightCorner(n, m) = -q.rows.transpose();
  p.hessian.bottomLeftCorner(m, n) = -q.rows;
  p.hessian.bottomRightCorner(m, m).setIdentity();
  p.gradient = Eigen::VectorXd::Zero(n + m);
  p.lower.resize(n + m);
  p.upper.resize(n + m);
  p.lower << q.lower, q.row_lower;
  p.upper << q.upper, q.row_upper;
  p.rows.resize(0, n + m);
  const Brute b = BruteForce(p);
  *residual = q.rows * b.x.head(n) - b.x.tail(m);
  return 2 * b.objective;
}

TEST(QpTest, InfeasibleRowsMatchBruteForceLexicographicOptimum) {
  std::mt19937 rng(31);
  std::normal_distribution<double> N(0, 1);
  QpSolver solver;
  int relaxed = 0;
  for (int trial = 0; trial < 150; ++trial) {
    RandomSpec spec;
    spec.n = 1 + trial % 3;
    spec.m = 1 + trial % 3;
    spec.all_boxed = true;
    spec.hessian = trial % 2 ? HessianKind::kPd : HessianKind::kRankDeficient;
    QpProblem q = RandomProblem(rng, spec);
    // Push row windows away so that they conflict with the box or with each other.
    for (int i = 0; i < spec.m; ++i) {
      const double shift = 4 * N(rng);
      q.row_lower[i] += shift;
      q.row_upper[i] += shift;
    }
    const QpResult r = solver.Solve(q);
    Eigen::VectorXd res;
    const double vmin = BruteMinViolation(q, &res);
    double v = 0;
    for (int i = 0; i < spec.m; ++i) {
      const double a = q.rows.row(i).dot(r.x);
      v += std::pow(std::max({0.0, q.row_lower[i] - a, a - q.row_upper[i]}), 2);
    }
    ASSERT_NEAR(v, vmin, 1e-9 * (1 + vmin)) << trial;
    if (r.status != QpStatus::kInfeasibleRelaxed) {
      ASSERT_EQ(r.status, QpStatus::kOptimal);
      ASSERT_LE(vmin, 1e-9);
      continue;
    }
    ++relaxed;
    ASSERT_GT(vmin, 1e-9);
    // Minimisers of the violation: a x - r* within the window (r* unique); brute force there.
    QpProblem shifted = q;
    shifted.row_lower += res;
    shifted.row_upper += res;
    const Brute b = BruteForce(shifted);
    ASSERT_TRUE(std::isfinite(b.objective));
    ASSERT_NEAR(r.objective, b.objective, 1e-8 * (1 + std::abs(b.objective))) << trial;
    ASSERT_NEAR(r.max_violation, res.cwiseAbs().maxCoeff(), 1e-8);
    ASSERT_LE(KktResidual(q, r), 1e-9);
  }
  EXPECT_GT(relaxed, 60);
}

TEST(QpTest, DegenerateDuplicatedRowsAndRowEqualToBound) {
  std::mt19937 rng(77);
  QpSolver solver;
  for (int trial = 0; trial < 300; ++trial) {
    RandomSpec spec = RandomSpecFor(rng, 4, 2);
    spec.all_boxed = trial % 2 == 0;
    QpProblem q = RandomProblem(rng, spec);
    const int m = static_cast<int>(q.rows.rows()), n = spec.n;
    // Append: a duplicate of row 0 (if any), a row e_0 whose window equals bound 0, a zero row.
    QpProblem d = q;
    const int extra = (m > 0 ? 1 : 0) + 2;
    d.rows.conservativeResize(m + extra, n);
    d.row_lower.conservativeResize(m + extra);
    d.row_upper.conservativeResize(m + extra);
    int i = m;
    if (m > 0) {
      d.rows.row(i) = q.rows.row(0);
      d.row_lower[i] = q.row_lower[0];
      d.row_upper[i] = q.row_upper[0];
      ++i;
    }
    d.rows.row(i).setZero();
    d.rows(i, 0) = 1;
    d.row_lower[i] = q.lower[0];
    d.row_upper[i] = q.upper[0];
    ++i;
    d.rows.row(i).setZero();
    d.row_lower[i] = -1;
    d.row_upper[i] = 1;
    const QpResult r = solver.Solve(d);
    ASSERT_EQ(r.status, QpStatus::kOptimal) << trial << " " << r.detail;
    ASSERT_LE(KktResidual(d, r), 1e-9) << trial << " n " << n << " m " << m << "\nH\n"
                                        << d.hessian << "\ng " << d.gradient.transpose()
                                        << "\nlo " << d.lower.transpose() << "\nhi "
                                        << d.upper.transpose() << "\nA\n" << d.rows << "\nrl "
                                        << d.row_lower.transpose() << "\nru "
                                        << d.row_upper.transpose() << "\nx " << r.x.transpose()
                                        << "\nmu_b " << r.bound_multipliers.transpose()
                                        << "\nmu_r " << r.row_multipliers.transpose()
                                        << " it " << r.iterations;
    QpSolver fresh;
    const QpResult r0 = fresh.Solve(q);  // the added rows change nothing
    ASSERT_NEAR(r.objective, r0.objective, 1e-9 * (1 + std::abs(r0.objective))) << trial;
  }
}

TEST(QpTest, ZeroRowOutsideItsWindowIsRelaxed) {
  QpProblem q;
  q.hessian = Eigen::MatrixXd::Identity(2, 2);
  q.gradient = Eigen::Vector2d(-1, -2);
  q.lower = Eigen::VectorXd::Constant(2, -5);
  q.upper = Eigen::VectorXd::Constant(2, 5);
  q.rows = Eigen::MatrixXd::Zero(1, 2);
  q.row_lower = Eigen::VectorXd::Constant(1, 0.5);
  q.row_upper = Eigen::VectorXd::Constant(1, 2);
  QpSolver solver;
  const QpResult r = solver.Solve(q);
  EXPECT_EQ(r.status, QpStatus::kInfeasibleRelaxed);
  EXPECT_NEAR(r.max_violation, 0.5, 1e-15);
  EXPECT_NEAR((r.x - Eigen::Vector2d(1, 2)).norm(), 0, 1e-14);
}

TEST(QpTest, LinearProgramInABoxEndsAtTheVertex) {
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0, 1);
  QpSolver solver;
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 1 + trial % 6;
    QpProblem q;
    q.hessian = Eigen::MatrixXd::Zero(n, n);
    q.gradient.resize(n);
    q.lower.resize(n);
    q.upper.resize(n);
    double best = 0;
    Eigen::VectorXd vertex(n);
    for (int i = 0; i < n; ++i) {
      q.gradient[i] = N(rng);
      q.lower[i] = -1 - std::abs(N(rng));
      q.upper[i] = 1 + std::abs(N(rng));
      vertex[i] = q.gradient[i] > 0 ? q.lower[i] : q.upper[i];
      best += q.gradient[i] * vertex[i];
    }
    q.rows.resize(0, n);
    const QpResult r = solver.Solve(q);
    ASSERT_EQ(r.status, QpStatus::kOptimal);
    EXPECT_NEAR(r.objective, best, 1e-12 * (1 + std::abs(best)));
    EXPECT_NEAR((r.x - vertex).norm(), 0, 1e-12);
    EXPECT_LE(KktResidual(q, r), 1e-12);
  }
}

TEST(QpTest, BealesCyclingLinearProgram) {
  // Beale's example, on which the simplex method with Dantzig's rule cycles from the degenerate
  // start x = 0 (all bounds and both rows active there). Optimum x = (1, 0, 1, 0), value -5/4.
  QpProblem q;
  q.hessian = Eigen::MatrixXd::Zero(4, 4);
  q.gradient = Eigen::Vector4d(-0.75, 20, -0.5, 6);
  q.lower = Eigen::Vector4d::Zero();
  q.upper = Eigen::Vector4d(kInf, kInf, 1, kInf);
  q.rows.resize(2, 4);
  q.rows << 0.25, -8, -1, 9, 0.5, -12, -0.5, 3;
  q.row_lower = Eigen::Vector2d::Constant(-kInf);
  q.row_upper = Eigen::Vector2d::Zero();
  QpSolver solver;
  const QpResult r = solver.Solve(q);
  ASSERT_EQ(r.status, QpStatus::kOptimal) << r.detail;
  EXPECT_NEAR(r.objective, -1.25, 1e-14);
  EXPECT_NEAR((r.x - Eigen::Vector4d(1, 0, 1, 0)).norm(), 0, 1e-14);
  EXPECT_LE(KktResidual(q, r), 1e-14);
  EXPECT_LT(r.iterations, 20);
}

TEST(QpTest, UnboundedIsReported) {
  QpSolver solver;
  // H = 0, g = (1, -1): x1 -> +inf decreases without end (x0 >= 0 bounded).
  QpProblem q;
  q.hessian = Eigen::MatrixXd::Zero(2, 2);
  q.gradient = Eigen::Vector2d(1, -1);
  q.lower = Eigen::Vector2d(0, 0);
  q.upper = Eigen::Vector2d(kInf, kInf);
  q.rows.resize(0, 2);
  EXPECT_EQ(solver.Solve(q).status, QpStatus::kUnbounded);
  // Rank-deficient H with a gradient outside its range along a free direction.
  q.hessian = Eigen::Matrix2d(Eigen::Vector2d(1, 0).asDiagonal());
  q.gradient = Eigen::Vector2d(0.5, 1);
  q.lower = Eigen::Vector2d(-1, -kInf);
  q.upper = Eigen::Vector2d(1, 3);
  EXPECT_EQ(solver.Solve(q).status, QpStatus::kUnbounded);
  // The same bounded by a row x0 + x1 >= -2: optimum x0 = -0.5, x1 = -1.5.
  q.rows = Eigen::RowVector2d(1, 1);
  q.row_lower = Eigen::VectorXd::Constant(1, -2);
  q.row_upper = Eigen::VectorXd::Constant(1, kInf);
  const QpResult r = solver.Solve(q);
  ASSERT_EQ(r.status, QpStatus::kOptimal);
  // min 1/2 x0^2 + 0.5 x0 + x1 with x1 = -2 - x0: 1/2 x0^2 - 0.5 x0 - 2 -> x0 = 0.5.
  EXPECT_NEAR(r.x[0], 0.5, 1e-12);
  EXPECT_NEAR(r.x[1], -2.5, 1e-12);
  EXPECT_LE(KktResidual(q, r), 1e-12);
}

TEST(QpTest, OneVariableAnalytic) {
  std::mt19937 rng(11);
  std::normal_distribution<double> N(0, 1);
  QpSolver solver;
  for (int trial = 0; trial < 200; ++trial) {
    const double h = trial % 4 == 0 ? 0.0 : std::abs(N(rng)), g = N(rng);
    const double lo = N(rng) - 1, hi = lo + std::abs(N(rng));
    QpProblem q;
    q.hessian = Eigen::MatrixXd::Constant(1, 1, h);
    q.gradient = Eigen::VectorXd::Constant(1, g);
    q.lower = Eigen::VectorXd::Constant(1, lo);
    q.upper = Eigen::VectorXd::Constant(1, hi);
    q.rows.resize(0, 1);
    const double expect = h > 0 ? std::clamp(-g / h, lo, hi) : (g > 0 ? lo : hi);
    const QpResult r = solver.Solve(q);
    ASSERT_EQ(r.status, QpStatus::kOptimal);
    EXPECT_NEAR(r.x[0], expect, 1e-12 * (1 + std::abs(expect)));
  }
}

TEST(QpTest, WarmStartResolveTakesAtMostOneIteration) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 300; ++trial) {
    const RandomSpec spec = RandomSpecFor(rng, 6, 6);
    const QpProblem q = RandomProblem(rng, spec);
    QpSolver solver;
    const QpResult cold = solver.Solve(q);
    ASSERT_EQ(cold.status, QpStatus::kOptimal);
    const QpResult warm = solver.Solve(q);
    ASSERT_EQ(warm.status, QpStatus::kOptimal);
    EXPECT_TRUE(warm.warm_started) << trial;
    EXPECT_LE(warm.iterations, 1) << trial;
    if (spec.hessian == HessianKind::kPd) {
      EXPECT_LE((warm.x - cold.x).cwiseAbs().maxCoeff(), 1e-9 * (1 + cold.x.norm())) << trial;
    }
    EXPECT_NEAR(warm.objective, cold.objective, 1e-10 * (1 + std::abs(cold.objective)));
  }
}

TEST(QpTest, WarmAndColdAgreeAlongSlowlyChangingProblems) {
  std::mt19937 rng(21);
  std::normal_distribution<double> N(0, 1);
  long warm_iterations = 0, cold_iterations = 0;
  for (int seq = 0; seq < 20; ++seq) {
    QpProblem q = InverseLike(rng, 3 + seq % 3, 3 + seq % 3, 2.0, 1e-3);
    const Eigen::VectorXd drift = 0.02 * Eigen::VectorXd::NullaryExpr(q.gradient.size(), [&] {
      return N(rng);
    });
    QpSolver warm_solver, cold_solver;
    QpOptions cold_options;
    cold_options.warm_start = false;
    for (int step = 0; step < 100; ++step) {
      q.gradient += drift;
      const QpResult w = warm_solver.Solve(q);
      const QpResult c = cold_solver.Solve(q, cold_options);
      ASSERT_EQ(w.status, QpStatus::kOptimal);
      ASSERT_EQ(c.status, QpStatus::kOptimal);
      ASSERT_LE((w.x - c.x).cwiseAbs().maxCoeff(), 1e-9) << seq << " " << step;
      ASSERT_LE(KktResidual(q, w), 1e-9);
      EXPECT_FALSE(c.warm_started);
      warm_iterations += w.iterations;
      cold_iterations += c.iterations;
    }
  }
  EXPECT_LT(warm_iterations, cold_iterations / 2);
}

TEST(QpTest, WarmAndColdAgreeWhenRowsDriftIntoInfeasibility) {
  // Stroke windows narrowing and moving: some solves feasible, some relaxed.
  std::mt19937 rng(55);
  std::normal_distribution<double> N(0, 1);
  int relaxed = 0, optimal = 0;
  for (int seq = 0; seq < 10; ++seq) {
    QpProblem q = InverseLike(rng, 4, 3, 1.0, 1e-2);
    if (seq % 2) q.upper.setConstant(1e30);  // "no force limit", as the actuators' default
    QpSolver warm_solver, cold_solver;
    QpOptions cold_options;
    cold_options.warm_start = false;
    for (int step = 0; step < 80; ++step) {
      const double width = 0.05 + 0.5 * std::abs(std::cos(0.07 * step + seq));
      for (int i = 0; i < q.rows.rows(); ++i) {
        const double centre = 1.5 * std::sin(0.05 * step + i + seq);
        q.row_lower[i] = centre - width;
        q.row_upper[i] = centre + width;
      }
      q.gradient += 0.01 * Eigen::VectorXd::NullaryExpr(q.gradient.size(), [&] { return N(rng); });
      const QpResult w = warm_solver.Solve(q);
      const QpResult c = cold_solver.Solve(q, cold_options);
      ASSERT_EQ(w.status, c.status) << seq << " " << step;
      ASSERT_LE((w.x - c.x).cwiseAbs().maxCoeff(), 1e-9) << seq << " " << step;
      ASSERT_NEAR(w.max_violation, c.max_violation, 1e-9);
      ASSERT_LE(KktResidual(q, w), 1e-9);
      (w.status == QpStatus::kInfeasibleRelaxed ? relaxed : optimal) += 1;
    }
  }
  EXPECT_GT(relaxed, 50);
  EXPECT_GT(optimal, 50);
}

TEST(QpTest, CopiedSolverKeepsItsWarmStart) {
  std::mt19937 rng(9);
  const QpProblem q = RandomProblem(rng, RandomSpec{});
  QpSolver solver;
  const QpResult first = solver.Solve(q);
  QpSolver copy = solver;
  const QpResult again = copy.Solve(q);
  EXPECT_TRUE(again.warm_started);
  EXPECT_LE((again.x - first.x).norm(), 1e-12);
  QpSolver moved = std::move(copy);
  EXPECT_TRUE(moved.Solve(q).warm_started);
  copy = solver;  // assignment after a move restores a usable solver
  EXPECT_TRUE(copy.Solve(q).warm_started);
}

TEST(QpTest, ResetWarmStartStartsCold) {
  std::mt19937 rng(4);
  const QpProblem q = RandomProblem(rng, RandomSpec{});
  QpSolver solver;
  solver.Solve(q);
  EXPECT_TRUE(solver.Solve(q).warm_started);
  solver.ResetWarmStart();
  EXPECT_FALSE(solver.Solve(q).warm_started);
}

TEST(QpTest, SteadyStateSolveDoesNotAllocate) {
  std::mt19937 rng(6);
  std::normal_distribution<double> N(0, 1);
  QpProblem q = InverseLike(rng, 5, 5, 2.0, 1e-3);
  QpSolver solver;
  QpResult result;
  solver.Solve(q, {}, &result);
  solver.Solve(q, {}, &result);
  const long before = g_allocations.load();
  for (int step = 0; step < 200; ++step) {
    q.gradient[step % 5] += 0.01 * N(rng);
    q.row_upper[step % 5] += 0.01 * N(rng);
    QpOptions options;
    options.warm_start = step % 3 != 0;
    solver.Solve(q, options, &result);
    ASSERT_NE(result.status, QpStatus::kInvalidProblem);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(QpTest, IndefiniteHessianIsRefused) {
  QpProblem q;
  q.hessian = Eigen::Matrix2d(Eigen::Vector2d(1, -1).asDiagonal());
  q.gradient = Eigen::Vector2d(0, 0.1);
  q.lower = Eigen::Vector2d(-1, -1);
  q.upper = Eigen::Vector2d(1, 1);
  q.rows.resize(0, 2);
  QpSolver solver;
  const QpResult r = solver.Solve(q);
  EXPECT_EQ(r.status, QpStatus::kInvalidProblem);
  EXPECT_NE(r.detail.find("not positive semidefinite"), std::string::npos) << r.detail;
  EXPECT_TRUE(r.x.isZero());
}

TEST(QpTest, InvalidInputIsRefusedWithDetail) {
  QpProblem good;
  good.hessian = Eigen::MatrixXd::Identity(2, 2);
  good.gradient = Eigen::Vector2d(1, 1);
  good.lower = Eigen::Vector2d(0, 0);
  good.upper = Eigen::Vector2d(1, 1);
  good.rows = Eigen::RowVector2d(1, 1);
  good.row_lower = Eigen::VectorXd::Constant(1, 0);
  good.row_upper = Eigen::VectorXd::Constant(1, 1);
  QpSolver solver;
  ASSERT_EQ(solver.Solve(good).status, QpStatus::kOptimal);
  auto expect = [&](const QpProblem& q, const std::string& text) {
    const QpResult r = solver.Solve(q);
    EXPECT_EQ(r.status, QpStatus::kInvalidProblem) << text;
    EXPECT_NE(r.detail.find(text), std::string::npos) << "detail: " << r.detail;
    EXPECT_EQ(r.x.size(), q.gradient.size());
    EXPECT_TRUE(r.x.isZero());
  };
  QpProblem q = good;
  q.hessian = Eigen::MatrixXd::Identity(3, 3);
  expect(q, "hessian is 3 x 3, expected 2 x 2");
  q = good;
  q.upper = Eigen::VectorXd::Ones(3);
  expect(q, "upper has size 3, expected 2");
  q = good;
  q.rows = Eigen::RowVector3d(1, 1, 1);
  expect(q, "rows is 1 x 3, expected 1 x 2");
  q = good;
  q.row_upper = Eigen::Vector2d(1, 1);
  expect(q, "row_upper has size 2, expected 1");
  q = good;
  q.gradient[1] = std::nan("");
  expect(q, "gradient[1] = nan is not finite");
  q = good;
  q.hessian(1, 0) = std::nan("");
  expect(q, "hessian(1, 0) = nan is not finite");
  q = good;
  q.rows(0, 1) = kInf;
  expect(q, "rows(0, 1) = inf is not finite");
  q = good;
  q.lower[0] = std::nan("");
  expect(q, "lower[0] is NaN");
  q = good;
  q.row_upper[0] = std::nan("");
  expect(q, "row_upper[0] is NaN");
  q = good;
  q.lower[1] = 2;
  expect(q, "lower[1] = 2 > upper[1] = 1");
  q = good;
  q.lower[0] = kInf;
  q.upper[0] = kInf;
  expect(q, "lower[0] = +inf");
  q = good;
  q.row_upper[0] = -kInf;
  q.row_lower[0] = -kInf;
  expect(q, "row_upper[0] = -inf");
  q = good;
  q.rows.resize(0, 2);  // m = 0 is fine, but the windows must then be empty
  expect(q, "row_lower has size 1, expected 0");
  QpOptions bad;
  bad.max_iterations = -1;
  EXPECT_EQ(solver.Solve(good, bad).detail, "options.max_iterations = -1 must be >= 0");
  bad = QpOptions{};
  bad.tolerance = std::nan("");
  EXPECT_EQ(solver.Solve(good, bad).detail, "options.tolerance = nan must be >= 0");
  // After an invalid problem the solver still works, cold.
  const QpResult r = solver.Solve(good);
  EXPECT_EQ(r.status, QpStatus::kOptimal);
  EXPECT_FALSE(r.warm_started);
}

TEST(QpTest, IterationCapReportsMaxIterations) {
  std::mt19937 rng(13);
  RandomSpec spec;
  spec.n = 8;
  spec.m = 8;
  spec.all_boxed = true;
  int capped = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const QpProblem q = RandomProblem(rng, spec);
    QpSolver solver;
    QpOptions options;
    options.max_iterations = 0;
    options.warm_start = false;
    const QpResult r = solver.Solve(q, options);
    if (r.status == QpStatus::kMaxIterations) {
      ++capped;
      EXPECT_EQ(r.iterations, 0);
      for (int i = 0; i < spec.n; ++i) {  // bounds always hold (rows only after phase 1)
        EXPECT_GE(r.x[i], q.lower[i]);
        EXPECT_LE(r.x[i], q.upper[i]);
      }
    } else {
      EXPECT_EQ(r.status, QpStatus::kOptimal);
    }
  }
  EXPECT_GT(capped, 10);
}

}  // namespace
}  // namespace pliant::inverse

#include "pliant/inverse/compliance.h"

#include <chrono>

#include "pliant/core/error.h"

namespace pliant::inverse {
namespace {
double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

void ComputeComplianceBlocks(fem::CholmodSolver& factor, const std::vector<int>& fixed_dofs,
                             const ConstraintRows& actuators, const ConstraintRows& effectors,
                             double scale, Eigen::MatrixXd& y, Eigen::MatrixXd& w_aa,
                             Eigen::MatrixXd& w_ea) {
  const int na = actuators.size();
  const int ne = effectors.size();
  w_aa.resize(na, na);
  w_ea.resize(ne, na);
  if (na == 0) return;
  // The right-hand sides H_a^T (3N x na, at most 9 non-zeros per column), fixed dofs zeroed.
  PLIANT_ASSERT(y.rows() > 0, "ComputeComplianceBlocks: size y to 3N x na first");
  Eigen::MatrixXd ht = actuators.TransposeDense(static_cast<int>(y.rows()));
  for (int d : fixed_dofs) ht.row(d).setZero();
  factor.SolveMany(ht, y);
  if (scale != 1.0) y *= scale;
  // W = H Y: each row of H touches at most 9 entries of Y's columns.
  auto rows_times_y = [&](const ConstraintRows& rows, Eigen::MatrixXd& w) {
    for (int i = 0; i < rows.size(); ++i) {
      const ConstraintRow& r = rows.rows[i];
      for (int j = 0; j < na; ++j) {
        double s = 0;
        for (size_t k = 0; k < r.nodes.size(); ++k)
          s += r.weights[k] * r.direction.dot(y.col(j).segment<3>(3 * r.nodes[k]));
        w(i, j) = s;
      }
    }
  };
  rows_times_y(actuators, w_aa);
  rows_times_y(effectors, w_ea);
}

QuasiStaticLinearization::QuasiStaticLinearization(fem::SoftBody& body, fem::TangentKind tangent)
    : body_(body), tangent_(tangent), k_(body.MakeMatrix()) {
  cholmod_.Analyze(k_);
  f_.resize(body.num_dofs());
}

bool QuasiStaticLinearization::Update(const Eigen::VectorXd& x, const ConstraintRows& actuators,
                                      const ConstraintRows& effectors,
                                      const Eigen::VectorXd& lambda, ComplianceBlocks* out) {
  const auto start = std::chrono::steady_clock::now();
  out->valid = false;
  body_.ComputeForce(x, f_);
  body_.AssembleStiffness(1.0, tangent_, k_);
  body_.FinishSystem(0.0, k_);
  const bool ok = cholmod_.Factorize(k_);
  timings_.factor_seconds = SecondsSince(start);
  if (!ok) return false;
  const auto solve_start = std::chrono::steady_clock::now();
  // The residual without the actuators: f(x) carries H_a^T lambda, remove it.
  actuators.AddTransposeTimes(-lambda, f_);
  body_.ProjectFixed(f_);
  cholmod_.Solve(f_, dx_);
  x_free_ = x + dx_;
  y_.resize(body_.num_dofs(), actuators.size());
  ComputeComplianceBlocks(cholmod_, body_.fixed_dofs(), actuators, effectors, 1.0, y_, out->w_aa,
                          out->w_ea);
  out->actuator_free = actuators.Evaluate(x_free_);
  out->effector_free = effectors.Evaluate(x_free_);
  out->actuator_now = actuators.Evaluate(x);
  out->effector_now = effectors.Evaluate(x);
  out->lambda = lambda;
  out->valid = true;
  timings_.compliance_seconds = SecondsSince(solve_start);
  return true;
}

ImplicitEulerLinearization::ImplicitEulerLinearization(fem::SoftBody& body,
                                                       const fem::ImplicitEulerOptions& options)
    : body_(body), options_(options), a_(body.MakeMatrix()) {
  cholmod_.Analyze(a_);
  f_.resize(body.num_dofs());
  kv_.resize(body.num_dofs());
}

bool ImplicitEulerLinearization::Update(const fem::SoftBodyState& state,
                                        const ConstraintRows& actuators,
                                        const ConstraintRows& effectors, ComplianceBlocks* out) {
  out->valid = false;
  if (!FreeMotion(state)) return false;
  Compliance(state, actuators, effectors, out);
  return true;
}

bool ImplicitEulerLinearization::FreeMotion(const fem::SoftBodyState& state) {
  const double h = options_.dt, am = options_.rayleigh_mass, ak = options_.rayleigh_stiffness;
  // As fem::ImplicitEulerSolver::Step: a = h (h + ak) K in the force pass, then + (1 + h am) M.
  body_.ComputeForceAndStiffness(state.x, f_, h * (h + ak), a_, h * h);
  a_.Multiply(state.v, kv_);
  b_ = h * f_ - kv_ - (h * am) * body_.mass().cwiseProduct(state.v);
  // The interactions' own damping (on velocities relative to the shapes): h f_d(v + dv) ~
  // h f_d(v) - h C dv.
  fd_.setZero(b_.size());
  body_.AddInteractionDamping(state.v, fd_, h, a_);
  b_ += h * fd_;
  body_.ProjectFixed(b_);
  body_.FinishSystem(1 + h * am, a_);
  if (!cholmod_.Factorize(a_)) return false;
  cholmod_.Solve(b_, dv_free_);
  body_.ProjectFixed(dv_free_);
  x_free_ = state.x + h * (state.v + dv_free_);
  return true;
}

void ImplicitEulerLinearization::Compliance(const fem::SoftBodyState& state,
                                            const ConstraintRows& actuators,
                                            const ConstraintRows& effectors,
                                            ComplianceBlocks* out) {
  const double h = options_.dt;
  y_.resize(body_.num_dofs(), actuators.size());
  ComputeComplianceBlocks(cholmod_, body_.fixed_dofs(), actuators, effectors, h * h, y_,
                          out->w_aa, out->w_ea);
  y_ /= h * h;  // keep Y = A^-1 H_a^T for Step
  out->actuator_free = actuators.Evaluate(x_free_);
  out->effector_free = effectors.Evaluate(x_free_);
  out->actuator_now = actuators.Evaluate(state.x);
  out->effector_now = effectors.Evaluate(state.x);
  out->lambda = Eigen::VectorXd::Zero(actuators.size());
  out->valid = true;
}

void ImplicitEulerLinearization::Step(const Eigen::VectorXd& lambda,
                                      fem::SoftBodyState& state) const {
  const double h = options_.dt;
  Eigen::VectorXd dv = dv_free_ + h * (y_ * lambda);
  body_.ProjectFixed(dv);
  state.v += dv;
  state.x += h * state.v;
  state.time += h;
}

}  // namespace pliant::inverse

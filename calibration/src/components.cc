#include "pliant/calibration/components.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "pliant/core/node.h"
#include "pliant/core/registry.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::calibration {

void DiscLoad::Init() {
  const auto& p = position.value();
  const auto& tri = triangles.value();
  const auto& n = nodes.value();
  const auto& f = loads.value();
  PLIANT_CHECK_INPUT(n.size() == f.size(), loads.location(), Describe(), ": loads has ", f.size(),
                     " forces for ", n.size(), " nodes (expected one per node)");
  const int num = static_cast<int>(p.size());
  for (const fem::Triangle& t : tri)
    for (int v : t)
      PLIANT_CHECK_INPUT(v >= 0 && v < num, triangles.location(), Describe(),
                         ": triangle vertex ", v, " out of range [0, ", num, ")");
  std::vector<double> area(p.size(), 0.0);
  for (const fem::Triangle& t : tri) {
    const double a = 0.5 * (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]).norm();
    for (int v : t) area[v] += a / 3.0;
  }
  const std::vector<fem::Vec3> normal = fem::VertexNormals(p, tri);
  std::vector<int> out_index;
  std::vector<fem::Vec3> out_force;
  const double r = radius.value();
  for (std::size_t k = 0; k < n.size(); ++k) {
    const int c = n[k];
    PLIANT_CHECK_INPUT(c >= 0 && c < num, nodes.location(), Describe(), ": node ", c,
                       " out of range [0, ", num, ")");
    std::vector<int> disc;
    double total = 0;
    if (r > 0 && area[c] > 0) {
      for (int i = 0; i < num; ++i) {
        if (area[i] <= 0 || (p[i] - p[c]).norm() > r) continue;
        if (normal[i].dot(normal[c]) < 0.5) continue;  // not the same face of the object
        disc.push_back(i);
        total += area[i];
      }
    }
    if (disc.size() <= 1 || total <= 0) {
      out_index.push_back(c);
      out_force.push_back(f[k]);
      continue;
    }
    for (int i : disc) {
      out_index.push_back(i);
      out_force.push_back(f[k] * (area[i] / total));
    }
  }
  indices.set(std::move(out_index));
  forces.set(std::move(out_force));
}

namespace {

void AddParameterFields(const core::Base* b,
                        std::vector<std::pair<const core::BaseField*, std::uint64_t>>* out) {
  if (b == nullptr) return;
  for (const core::BaseField* f : b->fields())
    if (f->options().kind == core::FieldKind::kParameter) out->push_back({f, f->version()});
}

}  // namespace

void CalibrationSolver::Watch() {
  watched_.clear();
  AddParameterFields(topology.get(), &watched_);
  AddParameterFields(forceField.get(), &watched_);
  AddParameterFields(mass.get(), &watched_);
  AddParameterFields(contact.get(), &watched_);
  for (auto* c : constraints) AddParameterFields(c, &watched_);
  for (auto* c : partialConstraints) AddParameterFields(c, &watched_);
  for (auto* c : forces) AddParameterFields(c, &watched_);
  for (const core::BaseField* f : fields())
    if (f->options().kind == core::FieldKind::kParameter) watched_.push_back({f, f->version()});
  gravity_ = node()->context_gravity();
}

bool CalibrationSolver::ModelChanged() const {
  if (node()->context_gravity() != gravity_) return true;
  for (const auto& [field, version] : watched_)
    if (field->version() != version) return true;
  return false;
}

void CalibrationSolver::BwdInit() {
  Rebuild();
  rebuilds.set(0);
}

void CalibrationSolver::Rebuild() {
  const std::size_t n_mesh = topology->mesh().points.size();
  if (body_ != nullptr && (static_cast<std::size_t>(body_->num_nodes()) != n_mesh ||
                           state->position.value().size() != n_mesh)) {
    state->position.set({});  // a new mesh: start from its rest shape
    state->velocity.set({});
  }
  SoftBodySolverComponent::BwdInit();
  Watch();
  k_ = body_->MakeMatrix();
  std::vector<int> pattern = k_.row_start();
  pattern.insert(pattern.end(), k_.block_col().begin(), k_.block_col().end());
  if (pattern != pattern_) {
    if (linearSolver.value() == fem::LinearSolverOption::cholmod || cholmod_.analyzed())
      cholmod_.Analyze(k_);
    // The CG stop is set per Newton iteration (inexact Newton); refactorise once CG needs 8.
    pcg_ = std::make_unique<fem::FactorPcgSolver>(fem::FactorPcgOptions{1e-10, 50, 8});
    pattern_ = std::move(pattern);
  }
  const int n = body_->num_dofs();
  f_.setZero(n);
  dx_.setZero(n);
  x_trial_.setZero(n);
  f_trial_.setZero(n);
  const auto& p = topology->mesh().points;
  Eigen::AlignedBox3d box;
  for (const auto& q : p) box.extend(q);
  length_ = p.empty() ? 1.0 : std::max(box.diagonal().norm(), 1e-12);
  rebuilds.set(rebuilds.value() + 1);
}

void CalibrationSolver::Solve(const core::StepContext& context) {
  (void)context;
  if (ModelChanged()) {
    try {
      Rebuild();
    } catch (const core::InputError& e) {
      status.set("bad_model");
      SetInvalid(std::string("model rebuild failed: ") + e.what());
      return;
    }
  }
  CopyStateIn();
  if (!warmStart.value()) sim_.x = body_->RestState().x;
  Eigen::VectorXd& x = sim_.x;
  const bool conservative = forceField->method.value() != fem::FemMethodOption::large;
  Eigen::VectorXd f_ext = body_->ExternalLoad();
  body_->ProjectFixed(f_ext);
  body_->ComputeForce(x, f_);
  const double f_ref = std::max({f_ext.norm(), f_.norm(), 1e-300});
  std::string outcome = "max_iterations";
  int it = 0;
  double increment = 0;
  for (; it < maxIterations.value(); ++it) {
    if (f_.norm() <= forceTolerance.value() * f_ref &&
        (it > 0 ? increment <= displacementTolerance.value() * length_ : true)) {
      outcome = "converged";
      break;
    }
    body_->AssembleStiffness(1.0, fem::TangentKind::kExact, k_);
    body_->FinishSystem(0.0, k_);
    bool solved = false;
    if (linearSolver.value() == fem::LinearSolverOption::factor_pcg) {
      // Inexact Newton [Eisenstat & Walker 1996]: CG to eta |f|, eta -> 0 as |f| -> 0, which
      // keeps the quadratic convergence near the solution.
      pcg_->set_tolerance(std::clamp(f_.norm() / f_ref, 1e-12, 1e-3));
      solved = pcg_->Solve(k_, f_, dx_).ok && dx_.allFinite();
    } else {
      solved = cholmod_.Factorize(k_);
      if (solved) cholmod_.Solve(f_, dx_);
    }
    if (!solved) {  // exact tangent indefinite: the corotational one is PSD
      body_->AssembleStiffness(1.0, fem::TangentKind::kCorotational, k_);
      body_->FinishSystem(0.0, k_);
      if (!cholmod_.Factorize(k_)) {
        outcome = "linear_solver_failed";
        break;
      }
      cholmod_.Solve(f_, dx_);
    }
    body_->ProjectFixed(dx_);
    const double e0 = body_->potential_energy();
    const double slope = f_.dot(dx_);
    const double f0 = f_.norm();
    double alpha = 1.0;
    for (int cut = 0; cut <= 10; ++cut) {
      x_trial_ = x + alpha * dx_;
      body_->ComputeForce(x_trial_, f_trial_);
      const bool accept = conservative
                              ? body_->potential_energy() <= e0 - 1e-4 * alpha * slope +
                                                                 1e-12 * std::abs(e0)
                              : f_trial_.norm() < f0;
      if (accept || cut == 10) break;
      alpha *= 0.5;
    }
    x = x_trial_;
    f_.swap(f_trial_);
    increment = alpha * dx_.lpNorm<Eigen::Infinity>();
    if (!x.allFinite()) {
      outcome = "diverged";
      break;
    }
  }
  if (it == maxIterations.value() && f_.norm() <= forceTolerance.value() * f_ref &&
      increment <= displacementTolerance.value() * length_)
    outcome = "converged";
  sim_.v.setZero();
  CopyStateOut();
  status.set(outcome);
  newtonIterations.set(it);
  residual.set(f_.norm() / f_ref);
  analyses.set(cholmod_.num_analyses() + pcg_->cholmod().num_analyses());
  factorizations.set(cholmod_.num_factorizations() + pcg_->num_refactorizations());
  if (outcome == "linear_solver_failed" || outcome == "diverged")
    SetInvalid("Newton: " + outcome);
}

PLIANT_REGISTER_COMPONENT(DiscLoad, "ForceField",
                          "Point loads spread as a uniform traction over a surface disc");
PLIANT_REGISTER_COMPONENT(CalibrationSolver, "Solver",
                          "Static Newton equilibrium that follows parameter changes (calibration)");

}  // namespace pliant::calibration

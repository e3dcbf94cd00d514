#include "pliant/calibration/components.h"

#include <algorithm>
#include <tuple>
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

bool CalibrationSolver::OnlyMaterialChanged() const {
  if (body_ == nullptr || newton_ == nullptr || node()->context_gravity() != gravity_) return false;
  bool any = false;
  for (const auto& [field, version] : watched_) {
    if (field->version() == version) continue;
    const bool material = field == &forceField->youngModulus ||
                          field == &forceField->poissonRatio ||
                          field == &forceField->youngModulusPerElement;
    if (!material) return false;
    any = true;
  }
  return any;
}

void CalibrationSolver::BwdInit() {
  Rebuild();
  rebuilds.set(0);
  materialUpdates.set(0);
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
  fem::StaticNewtonOptions o;  // exact tangent, energy line search, corotational fallback
  o.max_iterations = maxIterations.value();
  o.force_tolerance = forceTolerance.value();
  o.displacement_tolerance = displacementTolerance.value();
  o.linear_solver = fem::ToLinearSolverKind(linearSolver.value());
  o.estimate_next_increment = estimateIncrement.value();
  const auto key = std::make_tuple(o.max_iterations, o.force_tolerance, o.displacement_tolerance,
                                   o.linear_solver, o.estimate_next_increment);
  if (newton_ != nullptr && key == newton_key_) {
    newton_->Rebind(*body_);  // only the model changed: keep the factorisations
  } else {
    newton_ = std::make_unique<fem::StaticNewtonSolver>(*body_, o);
    newton_key_ = key;
  }
  rebuilds.set(rebuilds.value() + 1);
}

void CalibrationSolver::Solve(const core::StepContext& context) {
  (void)context;
  if (ModelChanged()) {
    try {
      if (OnlyMaterialChanged()) {
        body_->SetMaterial(forceField->Parameters());
        Watch();
        materialUpdates.set(materialUpdates.value() + 1);
      } else {
        Rebuild();
      }
    } catch (const core::InputError& e) {
      status.set("bad_model");
      SetInvalid(std::string("model rebuild failed: ") + e.what());
      return;
    }
  }
  CopyStateIn();
  if (!warmStart.value()) sim_.x = body_->RestState().x;
  const fem::NewtonReport r = newton_->Solve(sim_);
  sim_.v.setZero();
  CopyStateOut();
  const std::string outcome(fem::NewtonStatusName(r.status));
  status.set(outcome);
  newtonIterations.set(r.iterations);
  residual.set(r.residual);
  analyses.set(newton_->num_analyses());
  factorizations.set(newton_->num_factorizations());
  if (r.status == fem::NewtonStatus::kLinearSolverFailed ||
      r.status == fem::NewtonStatus::kDiverged)
    SetInvalid("Newton: " + outcome);
}

PLIANT_REGISTER_COMPONENT(DiscLoad, "ForceField",
                          "Point loads spread as a uniform traction over a surface disc");
PLIANT_REGISTER_COMPONENT(CalibrationSolver, "Solver",
                          "Static Newton equilibrium that follows parameter changes (calibration)");

}  // namespace pliant::calibration

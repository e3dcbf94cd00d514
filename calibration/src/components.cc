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
    // The consistent nodal loads of a uniform traction over the disc: each triangle facing the
    // same way as c's vertex normal (within 60 degrees) is cut into m^2 sub-triangles of the
    // barycentric grid, m such that their size is below r / 16; a sub-triangle whose centroid
    // q lies within r of c adds its area times the linear shape functions at q to its
    // triangle's nodes. Then the weights are scaled to F. Unlike lumping on the nodes inside
    // the disc, this does not depend on how many nodes a coarse mesh puts there.
    std::vector<double> weight;
    std::vector<int> weight_node;
    double total = 0;
    if (r > 0 && area[c] > 0) {
      std::vector<double> w(p.size(), 0.0);
      for (const fem::Triangle& t : tri) {
        const fem::Vec3 e1 = p[t[1]] - p[t[0]], e2 = p[t[2]] - p[t[0]];
        const fem::Vec3 cross = e1.cross(e2);
        const double a = 0.5 * cross.norm();
        if (a <= 0 || cross.normalized().dot(normal[c]) < 0.5) continue;
        // Skip triangles entirely outside the disc (every point farther than r from c).
        const fem::Vec3 centroid = (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
        double reach = 0;
        for (int v : t) reach = std::max(reach, (p[v] - centroid).norm());
        if ((centroid - p[c]).norm() > r + reach) continue;
        const double longest = std::max({e1.norm(), e2.norm(), (p[t[2]] - p[t[1]]).norm()});
        const int m = std::clamp(static_cast<int>(std::ceil(16 * longest / r)), 1, 256);
        const double sub = a / (static_cast<double>(m) * m);
        // Sub-triangles of the grid (i, j) with barycentric step 1/m: m^2 in all, the upright
        // ones (i + j <= m - 1) and the inverted ones (i + j <= m - 2), each of area a / m^2.
        auto add = [&](double l1, double l2) {
          const double l0 = 1 - l1 - l2;
          const fem::Vec3 q = l0 * p[t[0]] + l1 * p[t[1]] + l2 * p[t[2]];
          if ((q - p[c]).norm() > r) return;
          w[t[0]] += sub * l0;
          w[t[1]] += sub * l1;
          w[t[2]] += sub * l2;
          total += sub;
        };
        for (int i = 0; i < m; ++i)
          for (int j = 0; i + j < m; ++j) {
            add((i + 1.0 / 3) / m, (j + 1.0 / 3) / m);
            if (i + j <= m - 2) add((i + 2.0 / 3) / m, (j + 2.0 / 3) / m);
          }
      }
      for (int i = 0; i < num; ++i)
        if (w[i] > 0) {
          weight.push_back(w[i]);
          weight_node.push_back(i);
        }
    }
    if (weight.size() <= 1 || total <= 0) {
      out_index.push_back(c);
      out_force.push_back(f[k]);
      continue;
    }
    for (std::size_t i = 0; i < weight.size(); ++i) {
      out_index.push_back(weight_node[i]);
      out_force.push_back(f[k] * (weight[i] / total));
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
  std::string outcome(fem::NewtonStatusName(r.status));
  // The St Venant-Kirchhoff energy depends on F^T F only, so a tetrahedron turned inside out
  // costs no more than its mirror image: an equilibrium with inverted elements is a spurious
  // branch (which a footprint load on a coarse mesh can reach), no state of the object. The
  // corotated energy of an inverted element (polar, svd) grows with the inversion instead.
  if (r.status == fem::NewtonStatus::kConverged && r.inverted_elements > 0 &&
      body_->hyperelastic() != nullptr &&
      body_->hyperelastic()->law() == fem::MaterialLaw::kStVenantKirchhoff)
    outcome = "inverted_elements";
  status.set(outcome);
  newtonIterations.set(r.iterations);
  residual.set(r.residual);
  analyses.set(newton_->num_analyses());
  factorizations.set(newton_->num_factorizations());
  if (r.status == fem::NewtonStatus::kLinearSolverFailed ||
      r.status == fem::NewtonStatus::kDiverged)
    SetInvalid("Newton: " + outcome);
  if (outcome == "inverted_elements")
    SetInvalid("the equilibrium has " + std::to_string(r.inverted_elements) +
               " inverted elements");
}

PLIANT_REGISTER_COMPONENT(DiscLoad, "ForceField",
                          "Point loads spread as a uniform traction over a surface disc");
PLIANT_REGISTER_COMPONENT(CalibrationSolver, "Solver",
                          "Static Newton equilibrium that follows parameter changes (calibration)");

}  // namespace pliant::calibration

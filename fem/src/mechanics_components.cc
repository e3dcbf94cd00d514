#include "pliant/fem/mechanics_components.h"

#include <cmath>

#include "pliant/core/node.h"
#include "pliant/core/registry.h"
#include "pliant/fem/boundary_conditions.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/regular_grid.h"

namespace pliant::fem {
namespace {

Eigen::Vector3i GridSize(const core::Field<std::vector<int>>& n, const std::string& who) {
  PLIANT_CHECK_INPUT(n.value().size() == 3, n.location(), who, ": n has ", n.value().size(),
                     " values, expected 3 (nodes along x, y, z)");
  return {n.value()[0], n.value()[1], n.value()[2]};
}

// Library errors carry no location: give them the component's.
template <typename F>
auto AtLocation(const core::SourceLocation& where, const std::string& who, F&& f) {
  try {
    return f();
  } catch (const core::InputError& e) {
    if (!e.location().empty()) throw;
    throw core::InputError(where, who + ": " + e.message());
  }
}

FemMethod ToMethod(FemMethodOption m) {
  switch (m) {
    case FemMethodOption::small:
      return FemMethod::kSmall;
    case FemMethodOption::large:
      return FemMethod::kLarge;
    case FemMethodOption::polar:
      return FemMethod::kPolar;
    case FemMethodOption::svd:
      return FemMethod::kSvd;
  }
  return FemMethod::kLarge;
}

}  // namespace

LinearSolverKind ToLinearSolverKind(LinearSolverOption option) {
  switch (option) {
    case LinearSolverOption::cg:
      return LinearSolverKind::kCg;
    case LinearSolverOption::cholmod:
      return LinearSolverKind::kCholmod;
    case LinearSolverOption::factor_pcg:
      return LinearSolverKind::kFactorPcg;
  }
  return LinearSolverKind::kCg;
}

TangentKind ToTangentKind(TangentOption option) {
  return option == TangentOption::exact ? TangentKind::kExact : TangentKind::kCorotational;
}

void RegularGridTopology::Init() {
  const Eigen::Vector3i size = GridSize(n, Describe());
  Publish(AtLocation(location(), Describe(),
                     [&] { return MakeRegularGridTetMesh(size, min.value(), max.value()); }));
}

void CylinderGridTopology::Init() {
  const Eigen::Vector3i size = GridSize(n, Describe());
  Publish(AtLocation(location(), Describe(), [&] {
    return MakeCylinderGridTetMesh(size, center.value(), axis.value(), radius.value(),
                                   length.value());
  }));
}

TetFemParameters TetrahedronFEMForceField::Parameters() const {
  TetFemParameters p;
  p.young_modulus = youngModulus.value();
  p.poisson_ratio = poissonRatio.value();
  p.method = ToMethod(method.value());
  p.law = material.value() == MaterialOption::stvenant_kirchhoff ? MaterialLaw::kStVenantKirchhoff
                                                                 : MaterialLaw::kCorotated;
  p.element_young_modulus = youngModulusPerElement.value();
  return p;
}

Eigen::VectorXd DiagonalMass::NodeMasses(const TetMesh& mesh) const {
  return LumpedMassFromDensity(mesh, massDensity.value());
}

Eigen::VectorXd UniformMass::NodeMasses(const TetMesh& mesh) const {
  return UniformNodeMasses(static_cast<int>(mesh.points.size()), totalMass.value());
}

void BoxROI::Init() {
  PLIANT_CHECK_INPUT(box.value().size() == 6, box.location(), Describe(), ": box has ",
                     box.value().size(), " values, expected 6 (xmin ymin zmin xmax ymax zmax)");
  const auto& b = box.value();
  indices.set(AtLocation(box.location(), Describe(), [&] {
    return SelectNodesInBox(position.value(), Vec3(b[0], b[1], b[2]), Vec3(b[3], b[4], b[5]));
  }));
}

std::vector<PointForce> ConstantForceField::Forces(int num_nodes) const {
  const auto& idx = indices.value();
  const auto& f = forces.value();
  PLIANT_CHECK_INPUT(f.size() == idx.size() || f.size() == 1, forces.location(), Describe(),
                     ": forces has ", f.size(), " values for ", idx.size(),
                     " indices (expected one per index, or one for all)");
  std::vector<PointForce> out;
  for (size_t k = 0; k < idx.size(); ++k) {
    PLIANT_CHECK_INPUT(idx[k] >= 0 && idx[k] < num_nodes, indices.location(), Describe(),
                       ": index ", idx[k], " out of range [0, ", num_nodes, ")");
    out.push_back({idx[k], f.size() == 1 ? f[0] : f[k]});
  }
  return out;
}

void SoftBodySolverComponent::BwdInit() {
  const TetMesh& mesh = topology->mesh();
  const std::string who = Describe();
  body_ = AtLocation(location(), who, [&] {
    return std::make_unique<SoftBody>(mesh, forceField->Parameters(), mass->NodeMasses(mesh));
  });
  std::vector<int> fixed;
  for (FixedConstraint* c : constraints) {
    for (int i : c->indices.value()) {
      PLIANT_CHECK_INPUT(i >= 0 && i < body_->num_nodes(), c->indices.location(), c->Describe(),
                         ": index ", i, " out of range [0, ", body_->num_nodes(), ")");
      fixed.push_back(i);
    }
  }
  body_->SetFixedNodes(fixed);
  std::vector<int> dofs;
  for (PartialFixedConstraint* c : partialConstraints) {
    for (int i : c->indices.value()) {
      PLIANT_CHECK_INPUT(i >= 0 && i < body_->num_nodes(), c->indices.location(), c->Describe(),
                         ": index ", i, " out of range [0, ", body_->num_nodes(), ")");
      for (int a = 0; a < 3; ++a)
        if (c->fixedDirections.value()[a] != 0) dofs.push_back(3 * i + a);
    }
  }
  body_->AddFixedDofs(dofs);
  std::vector<PointForce> loads;
  for (ConstantForceField* f : forces) {
    const auto more = f->Forces(body_->num_nodes());
    loads.insert(loads.end(), more.begin(), more.end());
  }
  body_->SetPointForces(loads);
  body_->SetGravity(node()->context_gravity(), useGravity.value());
  if (contact) {
    body_->SetPlane(
        PenaltyPlane{contact->normal.value(), contact->offset.value(), contact->stiffness.value()});
  }
  std::vector<BodyInteraction*> attached;
  for (BodyInteractionComponent* interaction : interactions) {
    interaction->Attach(*body_);
    attached.push_back(interaction);
  }
  body_->SetInteractions(std::move(attached));
  const size_t n = mesh.points.size();
  if (state->position.value().empty()) state->position.set(mesh.points);
  if (state->velocity.value().empty()) state->velocity.set(std::vector<Vec3>(n, Vec3::Zero()));
  PLIANT_CHECK_INPUT(state->position.value().size() == n, state->position.location(),
                     state->Describe(), ": position has ", state->position.value().size(),
                     " points but the topology ", n);
  PLIANT_CHECK_INPUT(state->velocity.value().size() == n, state->velocity.location(),
                     state->Describe(), ": velocity has ", state->velocity.value().size(),
                     " points but the topology ", n);
  sim_ = body_->RestState();
}

void SoftBodySolverComponent::CopyStateIn() {
  const auto& x = state->position.value();
  const auto& v = state->velocity.value();
  for (size_t i = 0; i < x.size(); ++i) {
    sim_.x.segment<3>(3 * i) = x[i];
    sim_.v.segment<3>(3 * i) = v[i];
  }
}

void SoftBodySolverComponent::CopyStateOut() {
  auto& x = state->position.edit();
  auto& v = state->velocity.edit();
  for (size_t i = 0; i < x.size(); ++i) {
    x[i] = sim_.x.segment<3>(3 * i);
    v[i] = sim_.v.segment<3>(3 * i);
  }
  forceField->invertedElements.set(body_->fem_data().num_inverted);
  for (BodyInteractionComponent* interaction : interactions) interaction->AtEndOfStep(sim_.x);
  if (contact) {
    contact->contactForce.set(body_->contact_force());
    contact->contacts.set(body_->num_contacts());
  }
}

void EulerImplicitSolver::Solve(const core::StepContext& context) {
  if (!solver_ || context.dt != dt_) {
    ImplicitEulerOptions o;
    o.dt = context.dt;
    o.rayleigh_stiffness = rayleighStiffness.value();
    o.rayleigh_mass = rayleighMass.value();
    o.linear_solver = ToLinearSolverKind(linearSolver.value());
    o.cg = CgOptions{iterations.value(), std::sqrt(tolerance.value()), threshold.value()};
    o.factor_pcg.refactor_iterations = refactorIterations.value();
    o.num_threads = threads.value();
    solver_ = std::make_unique<ImplicitEulerSolver>(*body_, o);
    dt_ = context.dt;
  }
  CopyStateIn();
  const StepReport r = solver_->Step(sim_);
  CopyStateOut();
  linearIterations.set(r.linear_iterations);
  refactorizations.set(solver_->num_refactorizations());
  if (!r.linear_converged && linearSolver.value() != LinearSolverOption::cg) {
    SetInvalid("linear solve failed (matrix not positive definite)");
  }
}

void StaticSolver::Solve(const core::StepContext& context) {
  if (!solver_) {
    StaticNewtonOptions o;
    o.max_iterations = maxIterations.value();
    o.force_tolerance = forceTolerance.value();
    o.displacement_tolerance = displacementTolerance.value();
    o.line_search = lineSearch.value();
    o.tangent = ToTangentKind(tangent.value());
    o.linear_solver = ToLinearSolverKind(linearSolver.value());
    solver_ = std::make_unique<StaticNewtonSolver>(*body_, o);
  }
  (void)context;
  CopyStateIn();
  const NewtonReport r = solver_->Solve(sim_);
  sim_.v.setZero();
  CopyStateOut();
  status.set(std::string(NewtonStatusName(r.status)));
  newtonIterations.set(r.iterations);
  residual.set(r.residual);
  if (r.status == NewtonStatus::kLinearSolverFailed || r.status == NewtonStatus::kDiverged) {
    SetInvalid(std::string("Newton: ") + std::string(NewtonStatusName(r.status)));
  }
}

PLIANT_REGISTER_COMPONENT(RegularGridTopology, "Topology",
                          "Regular grid cut into tetrahedra as SOFA's RegularGridTopology + "
                          "Hexa2TetraTopologicalMapping (swapping)");
PLIANT_REGISTER_COMPONENT(CylinderGridTopology, "Topology",
                          "SOFA's CylinderGridTopology cut into tetrahedra");
PLIANT_REGISTER_COMPONENT(MechanicalObject, "State", "Node positions and velocities");
PLIANT_REGISTER_COMPONENT(TetrahedronFEMForceField, "ForceField",
                          "Corotational linear tetrahedra: small, large, polar, svd");
PLIANT_REGISTER_COMPONENT(DiagonalMass, "Mass", "Lumped mass from a density (SOFA's DiagonalMass)");
PLIANT_REGISTER_COMPONENT(UniformMass, "Mass", "Equal mass on every node");
PLIANT_REGISTER_COMPONENT(BoxROI, "Engine", "Indices of the points inside a box");
PLIANT_REGISTER_COMPONENT(FixedConstraint, "Constraint", "Nodes held fixed");
PLIANT_REGISTER_COMPONENT(PartialFixedConstraint, "Constraint", "Nodes held along chosen axes");
PLIANT_REGISTER_COMPONENT(ConstantForceField, "ForceField", "Constant forces on nodes");
PLIANT_REGISTER_COMPONENT(PlaneContact, "Contact",
                          "Rigid frictionless unilateral penalty plane (the table)");
PLIANT_REGISTER_COMPONENT(EulerImplicitSolver, "Solver",
                          "Implicit Euler with Rayleigh damping, SOFA's EulerImplicitSolver");
PLIANT_REGISTER_COMPONENT(StaticSolver, "Solver", "Quasi-static Newton-Raphson equilibrium");

}  // namespace pliant::fem

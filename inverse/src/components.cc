#include "pliant/inverse/components.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "pliant/core/registry.h"
#include "pliant/fem/blas_threads.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::inverse {
namespace {

double Bound(double v) { return v >= 1e30 ? kInf : (v <= -1e30 ? -kInf : v); }
double Step(double v) { return v > 0 ? v : kInf; }

}  // namespace

// ---------------------------------------------------------------------------------------------

void ForcePointActuator::Init() {
  PLIANT_CHECK_INPUT(minForce.value() <= maxForce.value(), maxForce.location().empty()
                         ? minForce.location() : maxForce.location(),
                     Describe(), ": minForce = ", minForce.value(), " > maxForce = ",
                     maxForce.value());
  PLIANT_CHECK_INPUT(minDisplacement.value() <= maxDisplacement.value(),
                     maxDisplacement.location().empty() ? minDisplacement.location()
                                                        : maxDisplacement.location(),
                     Describe(), ": minDisplacement = ", minDisplacement.value(),
                     " > maxDisplacement = ", maxDisplacement.value());
  PLIANT_CHECK_INPUT(!direction.is_set() || direction.value().norm() > 0, direction.location(),
                     Describe(), ": direction is zero (give a non-zero vector, or leave it unset "
                     "for the inward surface normal)");
  const bool has_triangle = !triangle.value().empty();
  PLIANT_CHECK_INPUT(!(has_triangle && index.is_set()), triangle.location(), Describe(),
                     ": give either index or triangle, not both");
  PLIANT_CHECK_INPUT(has_triangle || index.value() >= 0, index.is_set() ? index.location()
                                                                       : location(),
                     Describe(), ": index = ", index.value(),
                     " (set index to a vertex, or triangle and barycentric)");
  if (has_triangle) {
    PLIANT_CHECK_INPUT(triangle.value().size() == 3, triangle.location(), Describe(),
                       ": triangle has ", triangle.value().size(), " indices, expected 3");
    const Vec3& b = barycentric.value();
    PLIANT_CHECK_INPUT(b.minCoeff() >= 0 && std::abs(b.sum() - 1) <= 1e-9,
                       barycentric.is_set() ? barycentric.location() : location(), Describe(),
                       ": barycentric = ", b.transpose(),
                       " must be >= 0 and sum to 1 (a point inside the triangle)");
  }
}

ActuatorLimits ForcePointActuator::Limits() const {
  ActuatorLimits l;
  l.min_force = Bound(minForce.value());
  l.max_force = Bound(maxForce.value());
  l.min_displacement = Bound(minDisplacement.value());
  l.max_displacement = Bound(maxDisplacement.value());
  l.max_force_step = Step(maxForceVariation.value());
  l.max_displacement_step = Step(maxDisplacementVariation.value());
  return l;
}

// ---------------------------------------------------------------------------------------------

void PositionEffector::Init() {
  PLIANT_CHECK_INPUT(!indices.value().empty(), indices.location(), Describe(),
                     ": indices is empty");
  PLIANT_CHECK_INPUT(weight.value().maxCoeff() > 0, weight.location(), Describe(),
                     ": weight = ", weight.value().transpose(),
                     " controls no axis (at least one must be > 0)");
  // Sized now, so that monitors fix their columns at their own Init.
  position.set(std::vector<Vec3>(indices.value().size(), Vec3::Zero()));
  error.set(std::vector<Vec3>(indices.value().size(), Vec3::Zero()));
}

// ---------------------------------------------------------------------------------------------

void TargetTrajectory::Init() {
  const std::string who = Describe();
  if (!filename.value().empty()) {
    PLIANT_CHECK_INPUT(times.value().empty() && waypoints.value().empty(), filename.location(),
                       who, ": give filename or times and waypoints, not both");
    std::filesystem::path path(filename.value());
    if (path.is_relative() && !location().file.empty())
      path = std::filesystem::path(location().file).parent_path() / path;
    PLIANT_CHECK_INPUT(std::filesystem::is_regular_file(path), filename.location(), who,
                       ": filename: cannot read '", path.string(), "'");
    waypoints_ = ReadWaypointsCsv(path.string());
  } else {
    const auto& t = times.value();
    const auto& p = waypoints.value();
    const size_t k = static_cast<size_t>(points.value());
    PLIANT_CHECK_INPUT(!t.empty(), times.is_set() ? times.location() : location(), who,
                       ": no waypoint (set times and waypoints, or filename)");
    PLIANT_CHECK_INPUT(p.size() == k * t.size(),
                       waypoints.is_set() ? waypoints.location() : location(), who,
                       ": waypoints has ", p.size(), " points, expected points x times = ", k,
                       " x ", t.size(), " = ", k * t.size());
    waypoints_ = {};
    for (size_t j = 0; j < t.size(); ++j) {
      waypoints_.times.push_back(t[j]);
      waypoints_.points.emplace_back(p.begin() + j * k, p.begin() + (j + 1) * k);
    }
    CheckWaypoints(waypoints_, times.location(), who);
  }
  position.set(Interpolate(waypoints_, 0.0));
}

void TargetTrajectory::Reset() { position.set(Interpolate(waypoints_, 0.0)); }

void TargetTrajectory::OnBeginStep(const core::StepContext& context) {
  // The target of this step is where the object should be at its end. Written in place (no
  // reallocation once sized, and no allocation in the QP loop's steady state).
  Interpolate(waypoints_, context.time + context.dt, &position.edit());
}

// ---------------------------------------------------------------------------------------------

void InverseFemSolver::Init() {
  fem::SoftBodySolverComponent::Init();
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const double mu = contacts[i]->ContactFriction();
    PLIANT_CHECK_INPUT(mu == 0, contacts.location(), Describe(), ": contacts: ",
                       dynamic_cast<core::Component*>(contacts[i])->Describe(),
                       " has friction ", mu,
                       "; the inverse problem's contact rows are frictionless (set friction=0)");
  }
  if (dynamics.value() != InverseDynamics::implicitEuler) {
    for (const core::Field<double>* f : {&rayleighStiffness, &rayleighMass}) {
      PLIANT_CHECK_INPUT(!f->is_set(), f->location(), Describe(), ": ", f->name(),
                         " applies to dynamics = implicitEuler only (dynamics is ",
                         core::FieldTraits<InverseDynamics>::Format(dynamics.value()), ")");
    }
  }
}

void InverseFemSolver::BwdInit() {
  fem::SoftBodySolverComponent::BwdInit();
  if (blasThreads.value() > 0) fem::SetBlasThreads(blasThreads.value());
  const std::string who = Describe();
  const fem::TetMesh& mesh = topology->mesh();
  const int n = body_->num_nodes();
  const fem::BoundarySurface boundary = fem::ExtractBoundary(mesh);
  actuator_rows_ = {};
  for (ForcePointActuator* a : actuators) {
    const std::string aw = a->Describe();
    ConstraintRow row;
    Vec3 normal;
    if (!a->triangle.value().empty()) {
      const auto& t = a->triangle.value();
      for (int i : t)
        PLIANT_CHECK_INPUT(i >= 0 && i < n, a->triangle.location(), aw, ": triangle vertex ", i,
                           " out of range [0, ", n, ") of ", topology->Describe());
      const fem::Triangle tri{t[0], t[1], t[2]};
      normal = OutwardTriangleNormal(mesh.points, boundary.triangles, tri);
      PLIANT_CHECK_INPUT(a->direction.is_set() || normal.norm() > 0, a->triangle.location(), aw,
                         ": triangle ", t[0], " ", t[1], " ", t[2],
                         " is not a boundary triangle, so it has no outward normal (set "
                         "direction)");
      row = TriangleRow(tri, a->barycentric.value(),
                        a->direction.is_set() ? a->direction.value() : Vec3(-normal));
    } else {
      const int i = a->index.value();
      PLIANT_CHECK_INPUT(i < n, a->index.location(), aw, ": index ", i, " out of range [0, ", n,
                         ") of ", topology->Describe());
      normal = OutwardVertexNormal(mesh.points, boundary.triangles, i);
      PLIANT_CHECK_INPUT(a->direction.is_set() || normal.norm() > 0, a->index.location(), aw,
                         ": vertex ", i,
                         " is not on the boundary surface, so it has no outward normal (set "
                         "direction)");
      row = VertexRow(i, a->direction.is_set() ? a->direction.value() : Vec3(-normal));
    }
    a->appliedDirection.set(row.direction);
    actuator_rows_.rows.push_back(std::move(row));
  }
  effector_rows_ = {};
  row_effector_.clear();
  row_point_.clear();
  row_axis_.clear();
  for (size_t e = 0; e < effectors.size(); ++e) {
    PositionEffector* eff = effectors[e];
    const auto& idx = eff->indices.value();
    PLIANT_CHECK_INPUT(eff->target.value().size() == idx.size(),
                       eff->target.is_set() ? eff->target.location() : eff->location(),
                       eff->Describe(), ": target has ", eff->target.value().size(),
                       " points for ", idx.size(), " indices (one per index)");
    for (size_t j = 0; j < idx.size(); ++j) {
      PLIANT_CHECK_INPUT(idx[j] >= 0 && idx[j] < n, eff->indices.location(), eff->Describe(),
                         ": index ", idx[j], " out of range [0, ", n, ") of ",
                         topology->Describe());
      for (int axis = 0; axis < 3; ++axis) {
        if (!(eff->weight.value()[axis] > 0)) continue;
        effector_rows_.rows.push_back(VertexRow(idx[j], Vec3::Unit(axis)));
        row_effector_.push_back(static_cast<int>(e));
        row_point_.push_back(static_cast<int>(j));
        row_axis_.push_back(axis);
      }
    }
  }
  Eigen::VectorXd rest(3 * n);
  for (int i = 0; i < n; ++i) rest.segment<3>(3 * i) = mesh.points[i];
  actuator_rest_ = actuator_rows_.Evaluate(rest);
  base_loads_ = body_->point_forces();
  for (UnilateralContactSource* c : contacts) c->AttachContacts(n, rest);

  fem::StaticNewtonOptions o;
  o.max_iterations = maxIterations.value();
  o.force_tolerance = forceTolerance.value();
  o.displacement_tolerance = displacementTolerance.value();
  o.tangent = fem::ToTangentKind(tangent.value());
  o.linear_solver = fem::ToLinearSolverKind(linearSolver.value());
  newton_.reset();
  linearization_.reset();
  euler_.reset();
  if (dynamics.value() == InverseDynamics::quasiStatic) {
    newton_ = std::make_unique<fem::StaticNewtonSolver>(*body_, o);
    linearization_ = std::make_unique<QuasiStaticLinearization>(*body_, o.tangent);
  }
  Reset();
}

void InverseFemSolver::Reset() {
  const int na = actuator_rows_.size();
  applied_ = InverseCommand{Eigen::VectorXd::Zero(na), {}, 0};
  command_.Publish(applied_);
  command_seen_ = command_.version();
  compliance_.Publish(FemSnapshot{});
  updates.set(0);
  linearizationError.set(0.0);
  euler_linearized_ = false;
  for (UnilateralContactSource* c : contacts) c->ResetContactShapes(0.0);
  contact_rows_ = {};
  contact_source_.clear();
  contact_offset_.resize(0);
  snapshot_.contacts = {};
  linearized_step_ = 0;
  contactRows.set(0);
  pushingContacts.set(0);
}

void InverseFemSolver::Solve(const core::StepContext& context) {
  if (dynamics.value() == InverseDynamics::implicitEuler) {
    SolveImplicitEuler(context);
    return;
  }
  command_.FetchIfNewer(&applied_, &command_seen_);
  // Forward: the equilibrium under the base loads, the newest actuator forces and the forces
  // of the contact rows found at the last equilibrium.
  const Eigen::VectorXd lambda_c = AppliedContactForces();
  std::vector<fem::PointForce> loads = base_loads_;
  for (int i = 0; i < actuator_rows_.size(); ++i)
    actuator_rows_.rows[i].AppendForces(applied_.lambda[i], loads);
  const std::vector<fem::PointForce> actuated = loads;
  for (int i = 0; i < held_rows_.size(); ++i)
    if (lambda_c[i] != 0) held_rows_.rows[i].AppendForces(lambda_c[i], loads);
  body_->SetPointForces(std::move(loads));
  CopyStateIn();
  const fem::NewtonReport r = newton_->Solve(sim_);
  sim_.v.setZero();
  CopyStateOut();
  newtonSeconds.set(r.seconds);
  newtonIterations.set(r.iterations);
  status.set(std::string(fem::NewtonStatusName(r.status)));
  if (r.status == fem::NewtonStatus::kLinearSolverFailed ||
      r.status == fem::NewtonStatus::kDiverged) {
    SetInvalid(std::string("forward Newton solve: ") +
               std::string(fem::NewtonStatusName(r.status)));
    return;
  }
  MeasureEffectors();
  const double end = context.time + context.dt;
  bool ok = false;
  if (contacts.size() == 0) {
    // Linearise at the new equilibrium and publish.
    ok = linearization_->Update(sim_.x, actuator_rows_, effector_rows_, applied_.lambda,
                                &snapshot_.blocks);
  } else {
    ReportContacts(lambda_c, end);
    // The contacts at the new equilibrium, linearised with the actuators. The free motion is
    // the one without actuators and without contacts: the body carries the actuator forces
    // and they are removed by lambda = (lambda_a, 0).
    DetectContacts(sim_.x, end);
    body_->SetPointForces(actuated);
    ConstraintRows rows = actuator_rows_;
    rows.rows.insert(rows.rows.end(), held_rows_.rows.begin(), held_rows_.rows.end());
    Eigen::VectorXd lambda_all = Eigen::VectorXd::Zero(rows.size());
    lambda_all.head(actuator_rows_.size()) = applied_.lambda;
    ok = linearization_->Update(sim_.x, rows, effector_rows_, lambda_all, &all_blocks_);
    if (ok) SplitBlocks(all_blocks_);
    snapshot_.blocks.valid = ok;
  }
  factorSeconds.set(linearization_->timings().factor_seconds);
  complianceSeconds.set(linearization_->timings().compliance_seconds);
  Publish(ok);
}

void InverseFemSolver::SolveImplicitEuler(const core::StepContext& context) {
  using Clock = std::chrono::steady_clock;
  command_.FetchIfNewer(&applied_, &command_seen_);
  if (!euler_ || context.dt != euler_dt_) {  // h is this solver's loop dt
    fem::ImplicitEulerOptions o;
    o.dt = context.dt;
    o.rayleigh_stiffness = rayleighStiffness.value();
    o.rayleigh_mass = rayleighMass.value();
    euler_ = std::make_unique<ImplicitEulerLinearization>(*body_, o);
    euler_dt_ = context.dt;
    euler_linearized_ = false;
  }
  // The actuators act through lambda only: the body carries its base loads.
  body_->SetPointForces(base_loads_);
  CopyStateIn();
  auto start = Clock::now();
  const double end = context.time + context.dt;
  if (!euler_linearized_) {  // first update (or after Reset): linearise the current state
    linearized_step_ = 0;
    if (!LinearizeEuler(end)) {
      Publish(false);
      return;
    }
  }
  // The step under the newest lambda, from the factor of the last update (no solve):
  // H x' = W lambda + delta_free exactly for the W the QP used (to round-off), so that the
  // linearisation error measures only a lambda computed on an older W (threaded loop).
  if (contacts.size() == 0) {
    euler_->Step(applied_.lambda, sim_);
  } else {
    const Eigen::VectorXd lambda_c = AppliedContactForces();
    Eigen::VectorXd lambda_all(applied_.lambda.size() + lambda_c.size());
    lambda_all << applied_.lambda, lambda_c;
    euler_->Step(lambda_all, sim_);
    ReportContacts(lambda_c, end);
  }
  CopyStateOut();
  newtonSeconds.set(std::chrono::duration<double>(Clock::now() - start).count());
  newtonIterations.set(0);
  status.set("stepped");
  MeasureEffectors();
  // Linearise the next step at the new state and publish.
  start = Clock::now();
  const bool ok = LinearizeEuler(end + context.dt);
  snapshot_.blocks.lambda = applied_.lambda;  // the forces held so far (variation limits)
  factorSeconds.set(std::chrono::duration<double>(Clock::now() - start).count());
  complianceSeconds.set(0.0);  // included in factorSeconds
  euler_linearized_ = ok;
  Publish(ok);
}

bool InverseFemSolver::LinearizeEuler(double time) {
  if (contacts.size() == 0) return euler_->Update(sim_, actuator_rows_, effector_rows_, &snapshot_.blocks);
  if (!euler_->FreeMotion(sim_)) return false;
  DetectContacts(euler_->x_free(), time);
  ConstraintRows rows = actuator_rows_;
  rows.rows.insert(rows.rows.end(), held_rows_.rows.begin(), held_rows_.rows.end());
  euler_->Compliance(sim_, rows, effector_rows_, &all_blocks_);
  SplitBlocks(all_blocks_);
  return true;
}

void InverseFemSolver::DetectContacts(const Eigen::VectorXd& x, double time) {
  contact_rows_.rows.clear();
  contact_source_.clear();
  kept_.clear();
  std::vector<double> offsets;
  const std::vector<int>& fixed = body_->fixed_dofs();
  const auto is_fixed = [&](int dof) { return std::binary_search(fixed.begin(), fixed.end(), dof); };
  for (std::size_t s = 0; s < contacts.size(); ++s) {
    contacts[s]->PoseContactShapes(time);
    contacts[s]->DetectUnilateral(x, found_);
    for (UnilateralContactSource::Found& f : found_) {
      // A row on fixed nodes only cannot move: the support takes its force.
      double free = 0;
      for (std::size_t k = 0; k < f.row.nodes.size(); ++k)
        for (int a = 0; a < 3; ++a)
          if (!is_fixed(3 * f.row.nodes[k] + a))
            free += std::abs(f.row.weights[k] * f.row.direction[a]);
      offsets.push_back(f.row.Evaluate(x) - f.gap);
      if (free > 1e-12) kept_.push_back(contact_rows_.size());
      contact_source_.push_back(static_cast<int>(s));
      contact_rows_.rows.push_back(std::move(f.row));
    }
  }
  // Every source reports over all its rows (a dropped one with no force); the problem holds
  // the others.
  contact_offset_ = Eigen::Map<const Eigen::VectorXd>(offsets.data(),
                                                      static_cast<Eigen::Index>(offsets.size()));
  held_rows_ = {};
  for (int i : kept_) held_rows_.rows.push_back(contact_rows_.rows[static_cast<std::size_t>(i)]);
  contactRows.set(static_cast<int>(kept_.size()));
}

void InverseFemSolver::SplitBlocks(const ComplianceBlocks& all) {
  const Eigen::Index na = actuator_rows_.size(), nc = held_rows_.size();
  ComplianceBlocks& a = snapshot_.blocks;
  a.w_aa = all.w_aa.topLeftCorner(na, na);
  a.w_ea = all.w_ea.leftCols(na);
  a.actuator_free = all.actuator_free.head(na);
  a.actuator_now = all.actuator_now.head(na);
  a.effector_free = all.effector_free;
  a.effector_now = all.effector_now;
  a.lambda = applied_.lambda;
  a.valid = all.valid;
  ContactBlocks& c = snapshot_.contacts;
  c.w_cc = all.w_aa.bottomRightCorner(nc, nc);
  c.w_ca = all.w_aa.bottomLeftCorner(nc, na);
  c.w_ec = all.w_ea.rightCols(nc);
  // g = h_c(x) - offset, at the free motion.
  c.gap_free.resize(nc);
  for (Eigen::Index j = 0; j < nc; ++j)
    c.gap_free[j] = all.actuator_free[na + j] - contact_offset_[kept_[static_cast<std::size_t>(j)]];
}

Eigen::VectorXd InverseFemSolver::AppliedContactForces() {
  const Eigen::Index nc = held_rows_.size();
  if (nc == 0) {
    lcpContactForces.set(false);
    return Eigen::VectorXd();
  }
  if (linearized_step_ != 0 && applied_.fem_step == linearized_step_ &&
      applied_.contact_lambda.size() == nc) {
    lcpContactForces.set(false);
    return applied_.contact_lambda;
  }
  Eigen::VectorXd lambda_c;
  ContactSetUnder(snapshot_.contacts, applied_.lambda, 5000, &lambda_c);
  lcpContactForces.set(true);
  return lambda_c;
}

void InverseFemSolver::ReportContacts(const Eigen::VectorXd& lambda_c, double time) {
  const Eigen::VectorXd gaps = contact_rows_.Evaluate(sim_.x) - contact_offset_;
  Eigen::VectorXd forces = Eigen::VectorXd::Zero(contact_rows_.size());
  int pushing = 0;
  for (std::size_t j = 0; j < kept_.size(); ++j) {
    forces[kept_[j]] = lambda_c[static_cast<Eigen::Index>(j)];
    if (lambda_c[static_cast<Eigen::Index>(j)] > 0) ++pushing;
  }
  pushingContacts.set(pushing);
  for (std::size_t s = 0; s < contacts.size(); ++s) {
    std::vector<double> f, g;
    for (std::size_t i = 0; i < contact_source_.size(); ++i) {
      if (contact_source_[i] != static_cast<int>(s)) continue;
      f.push_back(forces[static_cast<Eigen::Index>(i)]);
      g.push_back(gaps[static_cast<Eigen::Index>(i)]);
    }
    contacts[s]->ReportUnilateral(
        Eigen::Map<const Eigen::VectorXd>(f.data(), static_cast<Eigen::Index>(f.size())),
        Eigen::Map<const Eigen::VectorXd>(g.data(), static_cast<Eigen::Index>(g.size())), sim_.x,
        time);
  }
}

void InverseFemSolver::MeasureEffectors() {
  // Effector positions, and the linearisation error of the prediction made for this lambda.
  const Eigen::VectorXd h_e = effector_rows_.Evaluate(sim_.x);
  snapshot_.effector_positions.resize(effectors.size());
  for (size_t e = 0; e < effectors.size(); ++e) {
    const auto& idx = effectors[e]->indices.value();
    auto& p = snapshot_.effector_positions[e];
    p.resize(idx.size());
    for (size_t j = 0; j < idx.size(); ++j) p[j] = sim_.x.segment<3>(3 * idx[j]);
  }
  if (applied_.prediction.size() == h_e.size() && h_e.size() > 0) {
    // Per vertex: the distance over its controlled axes.
    double worst = 0, acc = 0;
    for (int r2 = 0; r2 < h_e.size(); ++r2) {
      const bool first = r2 == 0 || row_point_[r2] != row_point_[r2 - 1] ||
                         row_effector_[r2] != row_effector_[r2 - 1];
      if (first) acc = 0;
      acc += std::pow(h_e[r2] - applied_.prediction[r2], 2);
      worst = std::max(worst, std::sqrt(acc));
    }
    linearizationError.set(worst);
  }
  snapshot_.linearization_error = linearizationError.value();
}

bool InverseFemSolver::Publish(bool ok) {
  if (!ok) {
    status.set("factorization_failed");
    SetInvalid(dynamics.value() == InverseDynamics::implicitEuler
                   ? "the implicit-Euler matrix is not positive definite"
                   : "the tangent stiffness is not positive definite (is the body held?)");
    return false;
  }
  snapshot_.blocks.fem_step = static_cast<std::uint64_t>(updates.value() + 1);
  linearized_step_ = snapshot_.blocks.fem_step;
  compliance_.Publish(snapshot_);
  updates.set(updates.value() + 1);
  return true;
}

// ---------------------------------------------------------------------------------------------

void QPInverseSolver::Init() {
  // Sized now, so that monitors fix their columns at their own Init.
  lambda.set(std::vector<double>(model->actuators.size(), 0.0));
  delta.set(std::vector<double>(model->actuators.size(), 0.0));
}

void QPInverseSolver::BwdInit() {
  // The model's rows may be built after this (BwdInit runs children first): only what the
  // actuators give here; the row data is copied at the first solve (Prepare).
  input_.limits.clear();
  for (ForcePointActuator* a : model->actuators) input_.limits.push_back(a->Limits());
  Reset();
}

void QPInverseSolver::Prepare() {
  const InverseFemSolver& fem = *model.get();
  input_.actuator_rest = fem.actuator_rest();
  const int ne = fem.effector_rows().size();
  input_.targets.resize(ne);
  input_.weights.resize(ne);
  for (int r = 0; r < ne; ++r) {
    const PositionEffector* e = fem.effectors[fem.row_effector()[r]];
    input_.weights[r] = e->weight.value()[fem.row_axis()[r]];
  }
  prepared_ = true;
}

void QPInverseSolver::Reset() {
  snapshot_ = {};
  seen_ = 0;
  have_previous_ = false;
  qp_.ResetWarmStart();
  touching_.clear();
  touching_step_ = 0;
  status.set("waiting");
  solves.set(0);
}

void QPInverseSolver::Solve(const core::StepContext& context) {
  (void)context;
  InverseFemSolver& fem = *model.get();
  fem.compliance().FetchIfNewer(&snapshot_, &seen_);
  const ComplianceBlocks& blocks = snapshot_.blocks;
  if (!blocks.valid) {
    SetStatus("waiting");
    return;
  }
  if (!prepared_) Prepare();
  const int na = fem.actuator_rows().size();
  const int ne = fem.effector_rows().size();
  // The newest targets (fields: a trajectory, a draggable goal, the API).
  for (int r = 0; r < ne; ++r) {
    const PositionEffector* e = fem.effectors[fem.row_effector()[r]];
    const auto& t = e->target.value();
    const size_t j = static_cast<size_t>(fem.row_point()[r]);
    input_.targets[r] = j < t.size() ? t[j][fem.row_axis()[r]] : blocks.effector_now[r];
  }
  input_.blocks = &blocks;
  input_.epsilon = epsilon.value();
  if (have_previous_) {
    input_.lambda_prev = lambda_prev_;
    input_.stroke_prev = stroke_prev_;
  } else {
    input_.lambda_prev = blocks.lambda;
    input_.stroke_prev = blocks.actuator_now - input_.actuator_rest;
  }
  // Everything below writes into members sized by the first solve: a steady-state tick does
  // no heap allocation (tested in qp_tick_test.cc).
  QpOptions options;
  options.max_iterations = maxIterations.value();
  const Eigen::Index nc = snapshot_.contacts.size();
  if (nc == 0) {
    BuildInverseQp(input_, &problem_, &qp_workspace_);
    qp_.Solve(problem_, options, &result_);
    const QpResult& result = result_;
    SetStatus(QpStatusName(result.status));
    qpIterations.set(result.iterations);
    qpSeconds.set(result.seconds);
    solves.set(solves.value() + 1);
    contactRounds.set(1);
    touchingContacts.set(0);
    complementarity.set(0.0);
    if (result.status == QpStatus::kInvalidProblem || result.x.size() != na ||
        !result.x.allFinite()) {
      return;  // keep the previous forces; the status says why
    }
    Predict(input_, result.x, &prediction_);
    command_out_.contact_lambda.resize(0);
  } else {
    ContactQpOptions co;
    co.qp = options;
    co.max_rounds = contactIterations.value();
    // The contact set of the last tick on the same linearisation, else the contact LCP's
    // under the previous forces.
    std::vector<char> start;
    if (touching_step_ == blocks.fem_step && static_cast<Eigen::Index>(touching_.size()) == nc)
      start = touching_;
    const auto t0 = std::chrono::steady_clock::now();
    contact_result_ = SolveInverseContactQp(input_, snapshot_.contacts, std::move(start), qp_, co);
    const ContactQpResult& r = contact_result_;
    SetStatus(r.status == ContactQpStatus::kQpFailed ? QpStatusName(r.last_qp_status)
                                                     : ContactQpStatusName(r.status));
    qpIterations.set(r.qp_iterations);
    qpSeconds.set(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    solves.set(solves.value() + 1);
    contactRounds.set(r.rounds);
    touchingContacts.set(static_cast<int>(std::count(r.touching.begin(), r.touching.end(), 1)));
    complementarity.set(r.complementarity);
    if (r.status == ContactQpStatus::kQpFailed || !r.lambda_a.allFinite() ||
        !r.lambda_c.allFinite()) {
      return;  // keep the previous forces; the status says why
    }
    touching_ = r.touching;
    touching_step_ = blocks.fem_step;
    PredictWithContacts(input_, snapshot_.contacts, r.lambda_a, r.lambda_c, &prediction_);
    command_out_.contact_lambda = r.lambda_c;
  }
  const Eigen::VectorXd& x = nc == 0 ? result_.x : contact_result_.lambda_a;
  const InversePrediction& pred = prediction_;
  lambda_prev_ = x;
  stroke_prev_ = pred.strokes;
  have_previous_ = true;
  residual.set(pred.residual);
  // In place (sized at Init): readers in another thread never see a reallocation.
  std::copy(x.data(), x.data() + na, lambda.edit().begin());
  std::copy(pred.strokes.data(), pred.strokes.data() + na, delta.edit().begin());
  for (int i = 0; i < na; ++i) {
    fem.actuators[i]->force.set(x[i]);
    fem.actuators[i]->displacement.set(pred.strokes[i]);
  }
  // Positions and remaining error at the last equilibrium, per effector vertex.
  linearizationError.set(snapshot_.linearization_error);
  femUpdate.set(static_cast<int>(blocks.fem_step));
  for (size_t e = 0; e < fem.effectors.size(); ++e) {
    PositionEffector* eff = fem.effectors[e];
    auto& pos = eff->position.edit();
    const auto& now = snapshot_.effector_positions[e];
    std::copy(now.begin(), now.end(), pos.begin());
    auto& err = eff->error.edit();
    std::fill(err.begin(), err.end(), Vec3::Zero());
  }
  for (int r = 0; r < ne; ++r) {
    PositionEffector* e = fem.effectors[fem.row_effector()[r]];
    e->error.edit()[fem.row_point()[r]][fem.row_axis()[r]] =
        blocks.effector_now[r] - input_.targets[r];
  }
  for (PositionEffector* e : fem.effectors) {
    double worst = 0;
    for (const Vec3& v : e->error.value()) worst = std::max(worst, v.norm());
    e->errorNorm.set(worst);
  }
  command_out_.lambda = x;
  command_out_.prediction = pred.effectors;
  command_out_.fem_step = blocks.fem_step;
  fem.command().Publish(command_out_);  // copy-assigned into the mailbox: no allocation
}

void QPInverseSolver::SetStatus(std::string_view name) {
  // Assigned in place (no temporary string: "infeasible_relaxed" is too long for the small-
  // string buffer), and only when it changes.
  if (status.value() != name) status.edit().assign(name);
}

PLIANT_REGISTER_COMPONENT(ForcePointActuator, "Inverse",
                          "A fingertip force along a direction at a surface point, with force "
                          "and stroke limits (SoftRobots.Inverse's ForcePointActuator)");
PLIANT_REGISTER_COMPONENT(PositionEffector, "Inverse",
                          "Object vertices that should reach target positions");
PLIANT_REGISTER_COMPONENT(TargetTrajectory, "Inverse",
                          "Waypoints interpolated linearly in time (inline or CSV)");
PLIANT_REGISTER_COMPONENT(InverseFemSolver, "Solver",
                          "FEM loop of the inverse problem: forward static solve under the QP's "
                          "forces, tangent factorisation, compliance W and free motion");
PLIANT_REGISTER_COMPONENT(QPInverseSolver, "Solver",
                          "QP loop of the inverse problem: actuator forces that bring the "
                          "effectors to their targets within force and stroke limits");

}  // namespace pliant::inverse

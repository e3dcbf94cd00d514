#include "pliant/contact/lagrangian.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <tuple>

#include "body_collision.h"
#include "pliant/core/error.h"
#include "pliant/core/registry.h"
#include "pliant/fem/blas_threads.h"
#include "pliant/inverse/contact_pgs.h"

namespace pliant::contact {

namespace {

/// Two unit tangents completing the normal n to a right-handed frame (t1, t2, n).
std::pair<Vec3, Vec3> Tangents(const Vec3& n) {
  const Vec3 seed = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 t1 = n.cross(seed).normalized();
  return {t1, n.cross(t1)};
}

/// The row directions of a contact: its normal, then (per = 3) its two tangents.
std::array<Vec3, 3> Directions(const Contact& c) {
  const auto [t1, t2] = Tangents(c.normal);
  return {c.normal, t1, t2};
}

/// Appends the `per` rows of contact c: its object point along each direction.
void AppendRows(const Contact& c, int per, inverse::ConstraintRows& rows) {
  const std::array<Vec3, 3> directions = Directions(c);
  for (int d = 0; d < per; ++d) {
    inverse::ConstraintRow row;
    for (int a = 0; a < 3; ++a) {
      if (c.weights[a] == 0) continue;
      row.nodes.push_back(c.nodes[a]);
      row.weights.push_back(c.weights[a]);
    }
    row.direction = directions[d];
    rows.rows.push_back(std::move(row));
  }
}

/// The force on the object of a contact from its `per` multipliers.
Vec3 ForceOf(const Contact& c, int per, const double* lambda) {
  const std::array<Vec3, 3> directions = Directions(c);
  Vec3 f = Vec3::Zero();
  for (int d = 0; d < per; ++d) f += lambda[d] * directions[d];
  return f;
}

using internal::Gathered;

/// The contacts of every response at x.
Gathered GatherContacts(const std::vector<LagrangianContactResponse*>& responses,
                        const Eigen::VectorXd& x) {
  Gathered g;
  std::vector<Contact> found;
  for (std::size_t r = 0; r < responses.size(); ++r) {
    responses[r]->Detect(x, found);
    for (const Contact& c : found) {
      g.contacts.push_back(c);
      g.owner.push_back(static_cast<int>(r));
      g.mu.push_back(responses[r]->friction());
    }
  }
  return g;
}

/// The contact problem of `per` rows per contact: the unilateral LCP (per = 1) or Coulomb's.
inverse::PgsResult SolveRows(const Eigen::MatrixXd& w, const Eigen::VectorXd& delta_free,
                             const std::vector<double>& mu, int per,
                             const Eigen::VectorXd& lambda0, const inverse::PgsOptions& pgs) {
  if (per == 3) {
    const Eigen::Map<const Eigen::VectorXd> m(mu.data(), Eigen::Index(mu.size()));
    return inverse::SolveCoulombPgs(w, delta_free, m, lambda0, pgs);
  }
  const Eigen::Index n = delta_free.size();
  // Frictionless: the unilateral LCP exactly, by principal pivoting from the warm start's
  // pushing rows; Gauss-Seidel only if W is not numerically definite (duplicated rows).
  std::vector<char> pushing(static_cast<std::size_t>(n), 0);
  for (Eigen::Index i = 0; i < n && lambda0.size() == n; ++i)
    pushing[static_cast<std::size_t>(i)] = lambda0[i] > 0;
  inverse::PgsResult exact =
      inverse::SolveUnilateralLcp(w, delta_free, lambda0.size() == n ? pushing : std::vector<char>{});
  if (exact.converged) return exact;
  return inverse::SolveContactPgs(w, delta_free, Eigen::VectorXd::Zero(n),
                                  Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity()),
                                  lambda0, pgs);
}

/// Each response's outputs from its contacts: forces from the `per` multipliers of each
/// contact, gaps from their normal rows.
void ReportByResponse(const std::vector<LagrangianContactResponse*>& responses,
                      const Gathered& g, int per, const Eigen::VectorXd& lambda,
                      const Eigen::VectorXd& delta, double time) {
  for (std::size_t r = 0; r < responses.size(); ++r) {
    std::vector<Contact> mine;
    std::vector<Vec3> force;
    std::vector<bool> pushing;
    std::vector<double> gaps;
    for (std::size_t i = 0; i < g.contacts.size(); ++i) {
      if (g.owner[i] != static_cast<int>(r)) continue;
      const double* l = lambda.data() + per * Eigen::Index(i);
      mine.push_back(g.contacts[i]);
      force.push_back(ForceOf(g.contacts[i], per, l));
      pushing.push_back(l[0] > 0);
      gaps.push_back(delta[per * Eigen::Index(i)]);
    }
    responses[r]->Report(mine, force, pushing,
                         Eigen::Map<const Eigen::VectorXd>(gaps.data(), Eigen::Index(gaps.size())),
                         time);
  }
}

/// Rows per contact: three (normal and two tangents) if any response has friction, else one.
int RowsPerContact(const std::vector<LagrangianContactResponse*>& responses) {
  for (const LagrangianContactResponse* r : responses)
    if (r->friction() > 0) return 3;
  return 1;
}

}  // namespace

// ---------------------------------------------------------------------------- response

LagrangianContactResponse::LagrangianContactResponse()
    : collision_(std::make_unique<internal::BodyCollision>()) {}
LagrangianContactResponse::~LagrangianContactResponse() = default;

void LagrangianContactResponse::Init() { collision_->Build(models.get()); }

void LagrangianContactResponse::Attach(int num_nodes, const Eigen::VectorXd& x_rest) {
  collision_->Attach(*topology.get(), topology.location(), Describe(), num_nodes, x_rest,
                     group());
}

void LagrangianContactResponse::SetPoses(double time) { collision_->SetPoses(time); }
void LagrangianContactResponse::ResetPoses(double time) { collision_->ResetPoses(time); }

Vec3 LagrangianContactResponse::RigidDisplacement(const Contact& contact) const {
  return collision_->RigidDisplacement(contact);
}

void LagrangianContactResponse::Detect(const Eigen::VectorXd& x, std::vector<Contact>& contacts) {
  collision_->Detect(x, {.margin = proximity(),
                      .max_penetration = maxPenetration(),
                      .one_per_object_triangle = true}, contacts);
}

void LagrangianContactResponse::Report(const std::vector<Contact>& found,
                                       const std::vector<Vec3>& force,
                                       const std::vector<bool>& pushing,
                                       const Eigen::VectorXd& gaps, double time) {
  std::vector<Vec3> points, forces;
  contactForce.set(collision_->Report(found, force, pushing, time, points, forces));
  contacts.set(static_cast<int>(points.size()));
  contactPoints.set(std::move(points));
  contactForces.set(std::move(forces));
  penetration.set(gaps.size() > 0 ? std::max(0.0, -gaps.minCoeff()) : 0.0);
}

void LagrangianContactResponse::AttachContacts(int num_nodes, const Eigen::VectorXd& x_rest) {
  Attach(num_nodes, x_rest);
  unilateral_.clear();
}

void LagrangianContactResponse::DetectUnilateral(const Eigen::VectorXd& x,
                                                 std::vector<Found>& found) {
  Detect(x, unilateral_);
  found.clear();
  inverse::ConstraintRows rows;
  for (const Contact& c : unilateral_) {
    rows.rows.clear();
    AppendRows(c, 1, rows);
    found.push_back({std::move(rows.rows[0]), c.distance,
                     {c.rigid, c.nodes[0], c.nodes[1], c.nodes[2]}});
  }
}

void LagrangianContactResponse::ReportUnilateral(const Eigen::VectorXd& forces,
                                                 const Eigen::VectorXd& gaps,
                                                 const Eigen::VectorXd& x, double time) {
  PLIANT_ASSERT(forces.size() == static_cast<Eigen::Index>(unilateral_.size()) &&
                gaps.size() == forces.size());
  std::vector<Vec3> force;
  std::vector<bool> pushing;
  for (std::size_t i = 0; i < unilateral_.size(); ++i) {
    const double l = forces[static_cast<Eigen::Index>(i)];
    force.push_back(l * unilateral_[i].normal);
    pushing.push_back(l > 0);
    // The object point where the step ends, not where the contact was found.
    Contact& c = unilateral_[i];
    c.point_object = Vec3::Zero();
    for (int a = 0; a < 3; ++a) c.point_object += c.weights[a] * x.segment<3>(3 * c.nodes[a]);
  }
  Report(unilateral_, force, pushing, gaps, time);
}

// ---------------------------------------------------------------------------- solver

void ContactStaticSolver::BwdInit() {
  fem::SoftBodySolverComponent::BwdInit();
  const Eigen::VectorXd rest = body_->RestState().x;
  for (LagrangianContactResponse* r : responses) r->Attach(body_->num_nodes(), rest);
  per_ = RowsPerContact(responses.get());
  base_loads_ = body_->point_forces();
  fem::StaticNewtonOptions o;
  o.force_tolerance = 1e-10;
  o.displacement_tolerance = 1e-10;
  // The rounds of a step change the loads little: the last factor preconditions CG well.
  o.linear_solver = fem::LinearSolverKind::kFactorPcg;
  newton_ = std::make_unique<fem::StaticNewtonSolver>(*body_, o);
  linearization_ = std::make_unique<inverse::QuasiStaticLinearization>(*body_, o.tangent);
  Reset();
}

void ContactStaticSolver::Reset() {
  set_ = Set{};
  for (LagrangianContactResponse* r : responses) r->ResetPoses(0.0);
}

void ContactStaticSolver::SetLoads(const Set& set) {
  std::vector<fem::PointForce> loads = base_loads_;
  for (int i = 0; i < set.rows.size(); ++i)
    if (set.lambda[i] != 0) set.rows.rows[i].AppendForces(set.lambda[i], loads);
  body_->SetPointForces(std::move(loads));
}

void ContactStaticSolver::Gather(Set& set) {
  set = Set{};
  set.found = GatherContacts(responses.get(), sim_.x);
  std::vector<double> delta;
  for (std::size_t i = 0; i < set.found.contacts.size(); ++i) {
    const Contact& c = set.found.contacts[i];
    AppendRows(c, per_, set.rows);
    delta.push_back(c.distance);
    if (per_ == 3) {
      // The object point's motion since the step's start, less the rigid point's.
      const Vec3 moved_rigid = responses[set.found.owner[i]]->RigidDisplacement(c);
      Vec3 moved = Vec3::Zero();
      for (int a = 0; a < 3; ++a)
        moved += c.weights[a] *
                 (sim_.x.segment<3>(3 * c.nodes[a]) - x_start_.segment<3>(3 * c.nodes[a]));
      const std::array<Vec3, 3> directions = Directions(c);
      for (int d = 1; d < 3; ++d) delta.push_back(directions[d].dot(moved - moved_rigid));
    }
  }
  set.delta = Eigen::Map<const Eigen::VectorXd>(delta.data(), Eigen::Index(delta.size()));
  set.lambda = Eigen::VectorXd::Zero(set.delta.size());
  // Warm start from the same contact (response, rigid model, object nodes) last round: its
  // normal force, and its friction force projected on the new tangents.
  using Key = std::tuple<int, int, std::array<int, 3>>;
  std::map<Key, std::pair<double, Vec3>> last;
  for (std::size_t i = 0; i < set_.found.contacts.size(); ++i) {
    const Contact& c = set_.found.contacts[i];
    const double* lambda = set_.lambda.data() + per_ * Eigen::Index(i);
    last[{set_.found.owner[i], c.rigid, c.nodes}] = {
        lambda[0], ForceOf(c, per_, lambda) - lambda[0] * c.normal};
  }
  for (std::size_t i = 0; i < set.found.contacts.size(); ++i) {
    const Contact& c = set.found.contacts[i];
    const auto it = last.find({set.found.owner[i], c.rigid, c.nodes});
    if (it == last.end()) continue;
    const std::array<Vec3, 3> directions = Directions(c);
    set.lambda[per_ * Eigen::Index(i)] = it->second.first;
    for (int d = 1; d < per_; ++d)
      set.lambda[per_ * Eigen::Index(i) + d] = directions[d].dot(it->second.second);
  }
}

double ContactStaticSolver::Residual(const Set& set) const {
  if (per_ == 3) {
    const Eigen::Map<const Eigen::VectorXd> mu(set.found.mu.data(),
                                               Eigen::Index(set.found.mu.size()));
    return inverse::CoulombResidual(set.lambda, set.delta, mu);
  }
  const double inf = std::numeric_limits<double>::infinity();
  return inverse::ComplementarityResidual(set.lambda, set.delta,
                                          Eigen::VectorXd::Zero(set.delta.size()),
                                          Eigen::VectorXd::Constant(set.delta.size(), inf));
}

void ContactStaticSolver::Solve(const core::StepContext& context) {
  std::optional<fem::SerialLibrariesScope> serial;
  if (serialLibraries()) serial.emplace();
  for (LagrangianContactResponse* r : responses) r->SetPoses(context.time + context.dt);
  CopyStateIn();
  x_start_ = sim_.x;
  auto normal_sum = [&](const Set& set) {
    double sum = 0;
    for (Eigen::Index i = 0; i < set.lambda.size(); i += per_) sum += set.lambda[i];
    return sum;
  };
  std::string result = "max_iterations";
  int round = 0;
  double res = 0;
  for (; round < maxIterations.value(); ++round) {
    SetLoads(set_);
    const fem::NewtonReport report = newton_->Solve(sim_);
    if (report.status == fem::NewtonStatus::kLinearSolverFailed ||
        report.status == fem::NewtonStatus::kDiverged) {
      result = "newton_failed";
      break;
    }
    // A force on a contact that is no longer detected (it moved past the proximity) leaves
    // the equilibrium inconsistent: not converged, whatever the new set says.
    const double applied = normal_sum(set_);
    Set found;
    Gather(found);  // warm-started from set_, the last round's
    res = Residual(found);
    const bool lost = normal_sum(found) < applied * (1 - 1e-12);
    set_ = std::move(found);
    if (res <= gapTolerance.value() && !lost) {
      result = "converged";
      break;
    }
    // The problem over the contacts that touch (g < 0) or push (lambda_n > 0): W is formed for
    // their rows only; a contact left out that the solve makes penetrate is caught by the test
    // above and joins at the next round.
    std::vector<int> pick;  // contacts
    for (std::size_t c = 0; c < set_.found.contacts.size(); ++c) {
      const Eigen::Index i = per_ * Eigen::Index(c);
      if (set_.delta[i] < 0 || set_.lambda[i] > 0) pick.push_back(static_cast<int>(c));
    }
    if (pick.empty()) continue;  // nothing touches: the next Newton is free
    const Eigen::Index n = per_ * Eigen::Index(pick.size());
    inverse::ConstraintRows rows;
    Eigen::VectorXd lambda(n), delta(n);
    std::vector<double> mu(pick.size());
    for (std::size_t k = 0; k < pick.size(); ++k) {
      mu[k] = set_.found.mu[static_cast<std::size_t>(pick[k])];
      for (int d = 0; d < per_; ++d) {
        const Eigen::Index from = per_ * Eigen::Index(pick[k]) + d, to = per_ * Eigen::Index(k) + d;
        rows.rows.push_back(set_.rows.rows[static_cast<std::size_t>(from)]);
        lambda[to] = set_.lambda[from];
        delta[to] = set_.delta[from];
      }
    }
    SetLoads(set_);
    if (!linearization_->Update(sim_.x, rows, inverse::ConstraintRows{}, lambda, &blocks_)) {
      result = "factorization_failed";
      break;
    }
    const Eigen::VectorXd delta_free = delta - blocks_.actuator_now + blocks_.actuator_free;
    inverse::PgsOptions pgs;
    pgs.max_iterations = pgsIterations.value();
    pgs.tolerance = 1e-13;
    lambda = SolveRows(blocks_.w_aa, delta_free, mu, per_, lambda, pgs).lambda;
    set_.lambda.setZero();
    for (std::size_t k = 0; k < pick.size(); ++k)
      for (int d = 0; d < per_; ++d)
        set_.lambda[per_ * Eigen::Index(pick[k]) + d] = lambda[per_ * Eigen::Index(k) + d];
  }
  sim_.v.setZero();
  CopyStateOut();
  status.set(result);
  iterations.set(std::min(round + 1, maxIterations.value()));
  residual.set(res);
  int active = 0;
  for (Eigen::Index i = 0; i < set_.lambda.size(); i += per_)
    if (set_.lambda[i] > 0) ++active;
  activeContacts.set(active);
  ReportByResponse(responses.get(), set_.found, per_, set_.lambda, set_.delta,
                   context.time + context.dt);
  if (result == "newton_failed" || result == "factorization_failed")
    SetInvalid("contact solve: " + result);
}

// ---------------------------------------------------------------------------- dynamic solver

void ContactEulerSolver::BwdInit() {
  fem::SoftBodySolverComponent::BwdInit();
  const Eigen::VectorXd rest = body_->RestState().x;
  for (LagrangianContactResponse* r : responses) r->Attach(body_->num_nodes(), rest);
  per_ = RowsPerContact(responses.get());
  Reset();
}

void ContactEulerSolver::Reset() {
  last_force_.clear();
  for (LagrangianContactResponse* r : responses) r->ResetPoses(0.0);
}

void ContactEulerSolver::Solve(const core::StepContext& context) {
  std::optional<fem::SerialLibrariesScope> serial;
  if (serialLibraries()) serial.emplace();
  if (!linearization_ || context.dt != dt_) {
    fem::ImplicitEulerOptions o;
    o.dt = context.dt;
    o.rayleigh_stiffness = rayleighStiffness();
    o.rayleigh_mass = rayleighMass();
    linearization_ = std::make_unique<inverse::ImplicitEulerLinearization>(*body_, o);
    dt_ = context.dt;
  }
  const double end = context.time + context.dt;
  for (LagrangianContactResponse* r : responses) r->SetPoses(end);
  CopyStateIn();
  if (!linearization_->FreeMotion(sim_)) {
    status.set("factorization_failed");
    SetInvalid("contact solve: factorization_failed");
    return;
  }
  // Every contact at the free motion, per_ rows each: the normal, then (friction) two tangents.
  const Gathered g = GatherContacts(responses.get(), linearization_->x_free());
  const auto m = static_cast<Eigen::Index>(g.contacts.size());
  inverse::ConstraintRows rows;
  Eigen::VectorXd rigid_slip = Eigen::VectorXd::Zero(per_ * m);
  Eigen::VectorXd lambda0 = Eigen::VectorXd::Zero(per_ * m);
  for (Eigen::Index c = 0; c < m; ++c) {
    const Contact& k = g.contacts[static_cast<std::size_t>(c)];
    const std::array<Vec3, 3> directions = Directions(k);
    AppendRows(k, per_, rows);
    if (per_ == 3) {
      const Vec3 moved = responses[static_cast<std::size_t>(g.owner[c])]->RigidDisplacement(k);
      for (int d = 1; d < 3; ++d) rigid_slip[3 * c + d] = directions[d].dot(moved);
    }
    const auto it = last_force_.find({g.owner[c], k.rigid, k.nodes});
    if (it != last_force_.end())
      for (int d = 0; d < per_; ++d) lambda0[per_ * c + d] = directions[d].dot(it->second);
  }
  inverse::ComplianceBlocks blocks;
  linearization_->Compliance(sim_, rows, inverse::ConstraintRows{}, &blocks);
  // Normal rows: the gap at the free motion; tangent rows: the object point's motion over the
  // step relative to the rigid point's.
  Eigen::VectorXd delta_free = blocks.actuator_free - blocks.actuator_now - rigid_slip;
  for (Eigen::Index c = 0; c < m; ++c)
    delta_free[per_ * c] = g.contacts[static_cast<std::size_t>(c)].distance;
  inverse::PgsOptions pgs;
  pgs.max_iterations = pgsIterations();
  pgs.tolerance = pgsTolerance();
  const inverse::PgsResult solved = SolveRows(blocks.w_aa, delta_free, g.mu, per_, lambda0, pgs);
  linearization_->Step(solved.lambda, sim_);
  CopyStateOut();

  status.set(m == 0 || solved.converged ? "converged" : "max_iterations");
  iterations.set(solved.iterations);
  residual.set(solved.residual);
  last_force_.clear();
  int active = 0, sliding = 0;
  for (Eigen::Index c = 0; c < m; ++c) {
    const Contact& k = g.contacts[static_cast<std::size_t>(c)];
    const double* l = solved.lambda.data() + per_ * c;
    if (!(l[0] > 0)) continue;
    ++active;
    last_force_[{g.owner[c], k.rigid, k.nodes}] = ForceOf(k, per_, l);
    const double mu = g.mu[static_cast<std::size_t>(c)];
    if (per_ == 3 && mu > 0 && std::hypot(l[1], l[2]) >= mu * l[0] * (1 - 1e-9)) ++sliding;
  }
  activeContacts.set(active);
  slidingContacts.set(sliding);
  ReportByResponse(responses.get(), g, per_, solved.lambda, solved.delta, end);
}

PLIANT_REGISTER_COMPONENT(LagrangianContactResponse, "Contact",
                          "Contacts between rigid models and a FEM body as unilateral Lagrange "
                          "rows (solved by ContactStaticSolver or ContactEulerSolver)");
PLIANT_REGISTER_COMPONENT(ContactStaticSolver, "Solver",
                          "Quasi-static Newton with Lagrangian contacts (Coulomb friction as an "
                          "option): detection, compliance W = H K^-1 H^T, Gauss-Seidel, to a "
                          "fixed point");
PLIANT_REGISTER_COMPONENT(ContactEulerSolver, "Solver",
                          "Implicit Euler with Lagrangian contacts and Coulomb friction: free "
                          "motion, detection, W = h^2 H A^-1 H^T, non-smooth Gauss-Seidel");

}  // namespace pliant::contact

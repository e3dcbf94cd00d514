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

void LagrangianContactResponse::Detect(const Eigen::VectorXd& x, std::vector<Contact>& contacts,
                                       inverse::ConstraintRows& rows, Eigen::VectorXd& gaps) {
  Detect(x, contacts);
  rows.rows.clear();
  gaps.resize(static_cast<Eigen::Index>(contacts.size()));
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const Contact& c = contacts[i];
    inverse::ConstraintRow row;
    for (int a = 0; a < 3; ++a) {
      if (c.weights[a] == 0) continue;
      row.nodes.push_back(c.nodes[a]);
      row.weights.push_back(c.weights[a]);
    }
    row.direction = c.normal;
    rows.rows.push_back(std::move(row));
    gaps[static_cast<Eigen::Index>(i)] = c.distance;
  }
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

// ---------------------------------------------------------------------------- solver

void ContactStaticSolver::BwdInit() {
  fem::SoftBodySolverComponent::BwdInit();
  const Eigen::VectorXd rest = body_->RestState().x;
  for (LagrangianContactResponse* r : responses) {
    PLIANT_CHECK_INPUT(r->friction() == 0, r->friction.location(), Describe(), ": ",
                       r->Describe(), " has friction ", r->friction(),
                       "; the quasi-static solver is frictionless (use ContactEulerSolver)");
    r->Attach(body_->num_nodes(), rest);
  }
  base_loads_ = body_->point_forces();
  fem::StaticNewtonOptions o;
  o.force_tolerance = 1e-10;
  o.displacement_tolerance = 1e-10;
  newton_ = std::make_unique<fem::StaticNewtonSolver>(*body_, o);
  linearization_ = std::make_unique<inverse::QuasiStaticLinearization>(*body_, o.tangent);
  Reset();
}

void ContactStaticSolver::Reset() {
  set_ = Set{};
  owner_.clear();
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
  std::vector<int> owner;
  std::vector<Contact> found;
  inverse::ConstraintRows rows;
  Eigen::VectorXd gaps;
  std::vector<double> all_gaps;
  for (std::size_t r = 0; r < responses.size(); ++r) {
    responses[r]->Detect(sim_.x, found, rows, gaps);
    for (std::size_t i = 0; i < found.size(); ++i) {
      set.contacts.push_back(found[i]);
      set.rows.rows.push_back(rows.rows[i]);
      all_gaps.push_back(gaps[static_cast<Eigen::Index>(i)]);
      owner.push_back(static_cast<int>(r));
    }
  }
  set.gaps = Eigen::Map<const Eigen::VectorXd>(all_gaps.data(), Eigen::Index(all_gaps.size()));
  set.lambda = Eigen::VectorXd::Zero(set.gaps.size());
  // Warm start: the force of the same contact (response, rigid model, object nodes) last round.
  using Key = std::tuple<int, int, std::array<int, 3>>;
  std::map<Key, double> last;
  for (std::size_t i = 0; i < set_.contacts.size(); ++i)
    last[{owner_[i], set_.contacts[i].rigid, set_.contacts[i].nodes}] =
        set_.lambda[static_cast<Eigen::Index>(i)];
  for (std::size_t i = 0; i < set.contacts.size(); ++i) {
    const auto it = last.find({owner[i], set.contacts[i].rigid, set.contacts[i].nodes});
    if (it != last.end()) set.lambda[static_cast<Eigen::Index>(i)] = it->second;
  }
  owner_.swap(owner);
}

void ContactStaticSolver::Solve(const core::StepContext& context) {
  std::optional<fem::SerialLibrariesScope> serial;
  if (serialLibraries()) serial.emplace();
  for (LagrangianContactResponse* r : responses) r->SetPoses(context.time + context.dt);
  CopyStateIn();
  const double inf = std::numeric_limits<double>::infinity();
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
    const double applied = set_.lambda.size() > 0 ? set_.lambda.sum() : 0.0;
    Set found;
    Gather(found);  // warm-started from set_, the last round's
    const Eigen::VectorXd lo = Eigen::VectorXd::Zero(found.gaps.size());
    const Eigen::VectorXd hi = Eigen::VectorXd::Constant(found.gaps.size(), inf);
    res = inverse::ComplementarityResidual(found.lambda, found.gaps, lo, hi);
    const double kept = found.lambda.size() > 0 ? found.lambda.sum() : 0.0;
    const bool lost = kept < applied * (1 - 1e-12);
    set_ = std::move(found);
    if (res <= gapTolerance.value() && !lost) {
      result = "converged";
      break;
    }
    // The LCP over the rows that touch (g < 0) or push (lambda > 0): W is formed for those
    // only; a row left out that the solve makes penetrate is caught by the test above and
    // joins at the next round.
    std::vector<int> pick;
    for (Eigen::Index i = 0; i < set_.gaps.size(); ++i)
      if (set_.gaps[i] < 0 || set_.lambda[i] > 0) pick.push_back(static_cast<int>(i));
    if (pick.empty()) continue;  // nothing touches: the next Newton is free
    inverse::ConstraintRows rows;
    Eigen::VectorXd lambda(static_cast<Eigen::Index>(pick.size())), gaps(lambda.size());
    for (std::size_t k = 0; k < pick.size(); ++k) {
      rows.rows.push_back(set_.rows.rows[pick[k]]);
      lambda[static_cast<Eigen::Index>(k)] = set_.lambda[pick[k]];
      gaps[static_cast<Eigen::Index>(k)] = set_.gaps[pick[k]];
    }
    SetLoads(set_);
    if (!linearization_->Update(sim_.x, rows, inverse::ConstraintRows{}, lambda, &blocks_)) {
      result = "factorization_failed";
      break;
    }
    const Eigen::VectorXd gap_free = gaps - blocks_.actuator_now + blocks_.actuator_free;
    inverse::PgsOptions pgs;
    pgs.max_iterations = pgsIterations.value();
    pgs.tolerance = 1e-13;
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(lambda.size());
    const Eigen::VectorXd none = Eigen::VectorXd::Constant(lambda.size(), inf);
    lambda = inverse::SolveContactPgs(blocks_.w_aa, gap_free, zero, none, lambda, pgs).lambda;
    set_.lambda.setZero();
    for (std::size_t k = 0; k < pick.size(); ++k)
      set_.lambda[pick[k]] = lambda[static_cast<Eigen::Index>(k)];
  }
  sim_.v.setZero();
  CopyStateOut();
  status.set(result);
  iterations.set(std::min(round + 1, maxIterations.value()));
  residual.set(res);
  int active = 0;
  for (Eigen::Index i = 0; i < set_.lambda.size(); ++i)
    if (set_.lambda[i] > 0) ++active;
  activeContacts.set(active);
  for (std::size_t r = 0; r < responses.size(); ++r) {
    std::vector<Contact> mine;
    std::vector<Vec3> force;
    std::vector<bool> pushing;
    std::vector<double> gaps;
    for (std::size_t i = 0; i < set_.contacts.size(); ++i) {
      if (owner_[i] != static_cast<int>(r)) continue;
      const double lambda = set_.lambda[static_cast<Eigen::Index>(i)];
      mine.push_back(set_.contacts[i]);
      force.push_back(lambda * set_.contacts[i].normal);
      pushing.push_back(lambda > 0);
      gaps.push_back(set_.gaps[static_cast<Eigen::Index>(i)]);
    }
    responses[r]->Report(mine, force, pushing,
                         Eigen::Map<const Eigen::VectorXd>(gaps.data(), Eigen::Index(gaps.size())),
                         context.time + context.dt);
  }
  if (result == "newton_failed" || result == "factorization_failed")
    SetInvalid("contact solve: " + result);
}

// ---------------------------------------------------------------------------- dynamic solver

namespace {

/// Two unit tangents completing the normal n to a right-handed frame (t1, t2, n).
std::pair<Vec3, Vec3> Tangents(const Vec3& n) {
  const Vec3 seed = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 t1 = n.cross(seed).normalized();
  return {t1, n.cross(t1)};
}

}  // namespace

void ContactEulerSolver::BwdInit() {
  fem::SoftBodySolverComponent::BwdInit();
  const Eigen::VectorXd rest = body_->RestState().x;
  for (LagrangianContactResponse* r : responses) r->Attach(body_->num_nodes(), rest);
  Reset();
}

void ContactEulerSolver::Reset() {
  last_force_.clear();
  for (LagrangianContactResponse* r : responses) r->ResetPoses(0.0);
}

void ContactEulerSolver::Solve(const core::StepContext& context) {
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
  const Eigen::VectorXd& x_free = linearization_->x_free();
  // Every contact at the free motion, three rows each: the normal, then two tangents.
  std::vector<Contact> contacts, found;
  std::vector<int> owner;
  std::vector<double> mu;
  for (std::size_t r = 0; r < responses.size(); ++r) {
    responses[r]->Detect(x_free, found);
    for (const Contact& c : found) {
      contacts.push_back(c);
      owner.push_back(static_cast<int>(r));
      mu.push_back(responses[r]->friction());
    }
  }
  const auto m = static_cast<Eigen::Index>(contacts.size());
  inverse::ConstraintRows rows;
  Eigen::VectorXd rigid_slip(3 * m), lambda0 = Eigen::VectorXd::Zero(3 * m);
  for (Eigen::Index c = 0; c < m; ++c) {
    const Contact& k = contacts[static_cast<std::size_t>(c)];
    const auto [t1, t2] = Tangents(k.normal);
    const Vec3 moved = responses[static_cast<std::size_t>(owner[c])]->RigidDisplacement(k);
    const Vec3 directions[3] = {k.normal, t1, t2};
    const auto it = last_force_.find({owner[c], k.rigid, k.nodes});
    for (int d = 0; d < 3; ++d) {
      inverse::ConstraintRow row;
      for (int a = 0; a < 3; ++a) {
        if (k.weights[a] == 0) continue;
        row.nodes.push_back(k.nodes[a]);
        row.weights.push_back(k.weights[a]);
      }
      row.direction = directions[d];
      rows.rows.push_back(std::move(row));
      rigid_slip[3 * c + d] = d == 0 ? 0.0 : directions[d].dot(moved);
      if (it != last_force_.end()) lambda0[3 * c + d] = directions[d].dot(it->second);
    }
  }
  inverse::ComplianceBlocks blocks;
  linearization_->Compliance(sim_, rows, inverse::ConstraintRows{}, &blocks);
  // Normal rows: the gap at the free motion; tangent rows: the object point's motion over the
  // step relative to the rigid point's.
  Eigen::VectorXd delta_free(3 * m);
  for (Eigen::Index c = 0; c < m; ++c) {
    delta_free[3 * c] = contacts[static_cast<std::size_t>(c)].distance;
    for (int d = 1; d < 3; ++d)
      delta_free[3 * c + d] =
          blocks.actuator_free[3 * c + d] - blocks.actuator_now[3 * c + d] - rigid_slip[3 * c + d];
  }
  const Eigen::VectorXd mu_v = Eigen::Map<const Eigen::VectorXd>(mu.data(), m);
  inverse::PgsOptions pgs;
  pgs.max_iterations = pgsIterations();
  pgs.tolerance = pgsTolerance();
  const inverse::PgsResult solved =
      inverse::SolveCoulombPgs(blocks.w_aa, delta_free, mu_v, lambda0, pgs);
  linearization_->Step(solved.lambda, sim_);
  CopyStateOut();

  status.set(m == 0 || solved.converged ? "converged" : "max_iterations");
  iterations.set(solved.iterations);
  residual.set(solved.residual);
  last_force_.clear();
  int active = 0, sliding = 0;
  std::vector<std::vector<Contact>> mine(responses.size());
  std::vector<std::vector<Vec3>> force(responses.size());
  std::vector<std::vector<bool>> pushing(responses.size());
  std::vector<std::vector<double>> gaps(responses.size());
  for (Eigen::Index c = 0; c < m; ++c) {
    const Contact& k = contacts[static_cast<std::size_t>(c)];
    const auto [t1, t2] = Tangents(k.normal);
    const Eigen::Vector3d l = solved.lambda.segment<3>(3 * c);
    const Vec3 f = l[0] * k.normal + l[1] * t1 + l[2] * t2;
    const auto r = static_cast<std::size_t>(owner[c]);
    mine[r].push_back(k);
    force[r].push_back(f);
    pushing[r].push_back(l[0] > 0);
    gaps[r].push_back(solved.delta[3 * c]);
    if (l[0] > 0) {
      ++active;
      last_force_[{owner[c], k.rigid, k.nodes}] = f;
      if (mu[static_cast<std::size_t>(c)] > 0 &&
          l.tail<2>().norm() >= mu[static_cast<std::size_t>(c)] * l[0] * (1 - 1e-9))
        ++sliding;
    }
  }
  activeContacts.set(active);
  slidingContacts.set(sliding);
  for (std::size_t r = 0; r < responses.size(); ++r)
    responses[r]->Report(
        mine[r], force[r], pushing[r],
        Eigen::Map<const Eigen::VectorXd>(gaps[r].data(), Eigen::Index(gaps[r].size())), end);
}

PLIANT_REGISTER_COMPONENT(LagrangianContactResponse, "Contact",
                          "Contacts between rigid models and a FEM body as unilateral Lagrange "
                          "rows (solved by ContactStaticSolver)");
PLIANT_REGISTER_COMPONENT(ContactStaticSolver, "Solver",
                          "Quasi-static Newton with frictionless Lagrangian contacts: detection, "
                          "compliance W = H K^-1 H^T, projected Gauss-Seidel, to a fixed point");
PLIANT_REGISTER_COMPONENT(ContactEulerSolver, "Solver",
                          "Implicit Euler with Lagrangian contacts and Coulomb friction: free "
                          "motion, detection, W = h^2 H A^-1 H^T, non-smooth Gauss-Seidel");

}  // namespace pliant::contact

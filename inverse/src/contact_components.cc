#include "pliant/inverse/contact_components.h"

#include <cmath>
#include <limits>

#include "pliant/core/registry.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/inverse/contact_pgs.h"

namespace pliant::inverse {

void FingertipContact::Init() {
  PLIANT_CHECK_INPUT(!direction.is_set() || direction.value().norm() > 0, direction.location(),
                     Describe(), ": direction is zero (give a non-zero vector, or leave it unset "
                     "for the inward surface normal)");
}

void LagrangianContactSolver::BwdInit() {
  fem::SoftBodySolverComponent::BwdInit();
  const fem::TetMesh& mesh = topology->mesh();
  const int n = body_->num_nodes();
  const auto boundary = fem::ExtractBoundary(mesh).triangles;
  rows_ = {};
  const size_t nc = contacts.size();
  lo_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(nc));
  hi_.resize(static_cast<Eigen::Index>(nc));
  for (size_t i = 0; i < nc; ++i) {
    FingertipContact* c = contacts[i];
    const int v = c->index.value();
    PLIANT_CHECK_INPUT(v >= 0 && v < n, c->index.location(), c->Describe(), ": index ", v,
                       " out of range [0, ", n, ") of ", topology->Describe());
    const Vec3 normal = OutwardVertexNormal(mesh.points, boundary, v);
    PLIANT_CHECK_INPUT(c->direction.is_set() || normal.norm() > 0, c->index.location(),
                       c->Describe(), ": vertex ", v,
                       " is not on the boundary surface, so it has no outward normal (set "
                       "direction)");
    rows_.rows.push_back(VertexRow(v, c->direction.is_set() ? c->direction.value() : Vec3(-normal)));
    hi_[static_cast<Eigen::Index>(i)] =
        c->maxForce.value() >= 1e30 ? std::numeric_limits<double>::infinity() : c->maxForce.value();
  }
  Eigen::VectorXd x_rest(3 * n);
  for (int i = 0; i < n; ++i) x_rest.segment<3>(3 * i) = mesh.points[i];
  rest_ = rows_.Evaluate(x_rest);
  base_loads_ = body_->point_forces();
  fem::StaticNewtonOptions o;
  o.force_tolerance = 1e-10;
  o.displacement_tolerance = 1e-10;
  newton_ = std::make_unique<fem::StaticNewtonSolver>(*body_, o);
  linearization_ = std::make_unique<QuasiStaticLinearization>(*body_, o.tangent);
  Reset();
}

void LagrangianContactSolver::Reset() { lambda_ = Eigen::VectorXd::Zero(rows_.size()); }

void LagrangianContactSolver::SetLoads(const Eigen::VectorXd& lambda) {
  std::vector<fem::PointForce> loads = base_loads_;
  for (int i = 0; i < rows_.size(); ++i) rows_.rows[i].AppendForces(lambda[i], loads);
  body_->SetPointForces(std::move(loads));
}

void LagrangianContactSolver::Solve(const core::StepContext& context) {
  (void)context;
  const int nc = rows_.size();
  Eigen::VectorXd strokes(nc);
  for (int i = 0; i < nc; ++i) strokes[i] = contacts[i]->stroke.value();
  CopyStateIn();
  Eigen::VectorXd gap(nc);
  std::string result = "max_iterations";
  int round = 0;
  double res = 0;
  for (; round < maxIterations.value(); ++round) {
    SetLoads(lambda_);
    const fem::NewtonReport r = newton_->Solve(sim_);
    if (r.status == fem::NewtonStatus::kLinearSolverFailed ||
        r.status == fem::NewtonStatus::kDiverged) {
      result = "newton_failed";
      break;
    }
    gap = rows_.Evaluate(sim_.x) - rest_ - strokes;
    res = ComplementarityResidual(lambda_, gap, lo_, hi_);
    if (res <= gapTolerance.value()) {
      result = "converged";
      break;
    }
    if (!linearization_->Update(sim_.x, rows_, ConstraintRows{}, lambda_, &blocks_)) {
      result = "factorization_failed";
      break;
    }
    const Eigen::VectorXd gap_free = blocks_.actuator_free - rest_ - strokes;
    PgsOptions pgs;
    pgs.max_iterations = pgsIterations.value();
    pgs.tolerance = 1e-13;
    lambda_ = SolveContactPgs(blocks_.w_aa, gap_free, lo_, hi_, lambda_, pgs).lambda;
  }
  sim_.v.setZero();
  CopyStateOut();
  status.set(result);
  iterations.set(std::min(round + 1, maxIterations.value()));
  residual.set(res);
  int active = 0;
  for (int i = 0; i < nc; ++i) {
    contacts[i]->force.set(lambda_[i]);
    contacts[i]->gap.set(gap[i]);
    if (lambda_[i] > 0) ++active;
  }
  activeContacts.set(active);
  if (result == "newton_failed" || result == "factorization_failed")
    SetInvalid("contact solve: " + result);
}

PLIANT_REGISTER_COMPONENT(FingertipContact, "Contact",
                          "A position-controlled fingertip in unilateral contact with a vertex");
PLIANT_REGISTER_COMPONENT(LagrangianContactSolver, "Solver",
                          "Quasi-static frictionless fingertip contact by Lagrange multipliers "
                          "(projected Gauss-Seidel on the FEM compliance)");

}  // namespace pliant::inverse

// Contact by Lagrange multipliers between rigid collision models and a FEM body, quasi-static
// [Duriez et al., "Realistic haptic rendering of interacting deformable objects in virtual
// environments", IEEE TVCG 2006; Ficuciello et al., IROS 2018, Sec. VI]:
//
//   every detected contact c (within `proximity`) is a unilateral row: its signed distance
//   g_c(x) >= 0, its force lambda_c >= 0 along the contact normal, g_c lambda_c = 0.
//
// Each step of ContactStaticSolver iterates, with a cap and a status:
//   1. Newton equilibrium under the body's loads and the contact forces H^T lambda (dead loads);
//   2. detection at the equilibrium: the contact set and the nonlinear gaps g(x); stop when
//      complementarity holds on them to `gapTolerance` (no row with g < 0 and lambda = 0, no
//      force on a separated row);
//   3. linearise: W = H K^-1 H^T for those rows only (the inverse module's compliance:
//      one CHOLMOD factorisation, one solve per row), g(lambda) ~ g_free + W lambda;
//   4. solve the LCP by projected Gauss-Seidel, warm-started from the forces of the same
//      contacts in the last round; back to 1.
// Frictionless. A contact is identified across rounds by its rigid model and object nodes.
//
//   <LagrangianContactResponse name="contact" topology="@../mesh" models="@ball"/>
//   <ContactStaticSolver topology="@../mesh" state="@dof" forceField="@fem" mass="@mass"
//                        constraints="@fixed" responses="@contact"/>
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pliant/contact/components.h"
#include "pliant/inverse/compliance.h"
#include "pliant/inverse/constraint_rows.h"

namespace pliant::contact {

/// The contact set of a body and its rigid models as constraint rows.
class LagrangianContactResponse final : public core::Component {
 public:
  PLIANT_LINK(fem::VolumeMeshComponent, topology, "Mesh of the body (its boundary collides)",
              .required = true);
  PLIANT_LINK_LIST(RigidCollisionModel, models, "Rigid shapes the body touches",
                   .required = true);
  PLIANT_FIELD(double, proximity, 0.001, "m",
               "Contacts closer than this are rows of the problem (they may still separate)",
               .min = 0.0);
  PLIANT_FIELD(double, maxPenetration, 0.002, "m",
               "Deeper points are not contacts (the side of an open mesh is not trusted there)",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(int, group, -1, "", "Collision group of the body (see the models' group)");
  PLIANT_FIELD(Vec3, contactForce, Vec3::Zero(), "N", "Output: total contact force on the body",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, contacts, 0, "", "Output: rows pushing (lambda > 0) at the end of the step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, penetration, 0.0, "m",
               "Output: largest interpenetration (-g) at the end of the step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, contactPoints, {}, "m",
               "Output: object-side points of the pushing rows", .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, contactForces, {}, "N",
               "Output: the force on the object at each of them", .kind = core::FieldKind::kOutput);

  LagrangianContactResponse();
  ~LagrangianContactResponse() override;
  void Init() override;

  // Used by ContactStaticSolver.
  void Attach(int num_nodes, const Eigen::VectorXd& x_rest);
  void SetPoses(double time);
  /// The contacts at x, their rows (object point along the normal) and gaps g(x) (m).
  void Detect(const Eigen::VectorXd& x, std::vector<Contact>& contacts,
              inverse::ConstraintRows& rows, Eigen::VectorXd& gaps);
  /// Outputs of the end of a step.
  void Report(const std::vector<Contact>& contacts, const Eigen::VectorXd& lambda,
              const Eigen::VectorXd& gaps, double time);

 private:
  std::unique_ptr<internal::BodyCollision> collision_;
};

/// Quasi-static Newton with the Lagrangian contacts of its responses (see the top of the file).
class ContactStaticSolver final : public fem::SoftBodySolverComponent {
 public:
  PLIANT_LINK_LIST(LagrangianContactResponse, responses, "Contact sets of the body",
                   .required = true);
  PLIANT_FIELD(int, maxIterations, 30, "", "Newton / detect / linearise / LCP rounds per step",
               .min = 1.0);
  PLIANT_FIELD(double, gapTolerance, 1e-7, "m",
               "Converged when complementarity holds on the nonlinear gaps to this distance",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(int, pgsIterations, 5000, "", "Gauss-Seidel sweep cap per LCP", .min = 1.0);
  PLIANT_FIELD(bool, serialLibraries, true, "",
               "Run the BLAS and OpenMP under CHOLMOD on one thread during the step: its many "
               "small factorisations and solves gain less from their threads than the threads "
               "cost in spinning (fem/blas_threads.h)");
  PLIANT_FIELD(std::string, status, "", "",
               "Output: converged, max_iterations, newton_failed or factorization_failed",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, iterations, 0, "", "Output: rounds of the last step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, residual, 0.0, "m", "Output: complementarity residual of the last step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, activeContacts, 0, "", "Output: rows pushing (lambda > 0)",
               .kind = core::FieldKind::kOutput);

  void BwdInit() override;
  void Reset() override;
  void Solve(const core::StepContext& context) override;

 private:
  struct Set {
    std::vector<Contact> contacts;
    inverse::ConstraintRows rows;
    Eigen::VectorXd gaps, lambda;
  };
  void Gather(Set& set);
  void SetLoads(const Set& set);
  std::vector<fem::PointForce> base_loads_;
  std::unique_ptr<fem::StaticNewtonSolver> newton_;
  std::unique_ptr<inverse::QuasiStaticLinearization> linearization_;
  inverse::ComplianceBlocks blocks_;
  Set set_;
  std::vector<int> owner_;  // response of each row
};

}  // namespace pliant::contact

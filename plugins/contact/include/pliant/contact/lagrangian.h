// Contact by Lagrange multipliers between rigid collision models and a FEM body, quasi-static
// [Duriez et al., "Realistic haptic rendering of interacting deformable objects in virtual
// environments", IEEE TVCG 2006; Ficuciello et al., IROS 2018, Sec. VI]:
//
//   every detected contact c (within `proximity`) is a unilateral row: its signed distance
//   g_c(x) >= 0, its force lambda_c >= 0 along the contact normal, g_c lambda_c = 0.
//
// With friction (a response's `friction` mu > 0) every contact also has two tangent rows: the
// slip of the object point since the step's start relative to the rigid point's motion, under
// Coulomb's law (inverse::SolveCoulombPgs), the friction of quasi-static steps.
// Each step of ContactStaticSolver iterates, with a cap and a status:
//   1. Newton equilibrium under the body's loads and the contact forces H^T lambda (dead loads);
//   2. detection at the equilibrium: the contact set and the nonlinear gaps g(x); stop when
//      complementarity holds on them to `gapTolerance` (no row with g < 0 and lambda = 0, no
//      force on a separated row);
//   3. linearise: W = H K^-1 H^T for those rows only (the inverse module's compliance:
//      one CHOLMOD factorisation, one solve per row), g(lambda) ~ g_free + W lambda;
//   4. solve the LCP by projected Gauss-Seidel, warm-started from the forces of the same
//      contacts in the last round; back to 1.
// A contact is identified across rounds by its rigid model and object nodes.
//
//   <LagrangianContactResponse name="contact" topology="@../mesh" models="@ball"/>
//   <ContactStaticSolver topology="@../mesh" state="@dof" forceField="@fem" mass="@mass"
//                        constraints="@fixed" responses="@contact"/>
#pragma once

#include <array>
#include <compare>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pliant/contact/components.h"
#include "pliant/inverse/compliance.h"
#include "pliant/inverse/constraint_rows.h"
#include "pliant/inverse/contact_source.h"

namespace pliant::contact {

namespace internal {
/// The contacts of a solver's responses at one state, with the response and friction of each.
struct Gathered {
  std::vector<Contact> contacts;
  std::vector<int> owner;
  std::vector<double> mu;
};
}  // namespace internal

/// The contact set of a body and its rigid models as constraint rows; also the contact source
/// of the inverse problem with contacts (inverse::InverseFemSolver's `contacts`).
class LagrangianContactResponse final : public core::Component,
                                        public inverse::UnilateralContactSource {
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
  PLIANT_FIELD(double, friction, 0.0, "",
               "Coulomb friction coefficient mu (0: frictionless)",
               .min = 0.0);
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
  void ResetPoses(double time);
  /// The contacts at x (their signed distances are the gaps g(x), m).
  void Detect(const Eigen::VectorXd& x, std::vector<Contact>& contacts);
  /// See internal::BodyCollision::RigidDisplacement.
  Vec3 RigidDisplacement(const Contact& contact) const;
  /// Outputs of the end of a step: the force on the object at each contact (N), whether it
  /// pushes, and the gaps (m).
  void Report(const std::vector<Contact>& contacts, const std::vector<Vec3>& force,
              const std::vector<bool>& pushing, const Eigen::VectorXd& gaps, double time);

  // inverse::UnilateralContactSource: the normal rows of the contacts, for the inverse QP.
  void AttachContacts(int num_nodes, const Eigen::VectorXd& x_rest) override;
  void PoseContactShapes(double time) override { SetPoses(time); }
  void ResetContactShapes(double time) override { ResetPoses(time); }
  void DetectUnilateral(const Eigen::VectorXd& x, std::vector<Found>& found) override;
  void ReportUnilateral(const Eigen::VectorXd& forces, const Eigen::VectorXd& gaps,
                        const Eigen::VectorXd& x, double time) override;
  double ContactFriction() const override { return friction(); }

 private:
  std::unique_ptr<internal::BodyCollision> collision_;
  std::vector<Contact> unilateral_;  // the contacts of the last DetectUnilateral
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
  /// The contacts of one round: `per` rows each (the normal; with friction two tangents too),
  /// their nonlinear values delta (gap, then slips since the step's start, m) and forces.
  struct Set {
    internal::Gathered found;
    inverse::ConstraintRows rows;
    Eigen::VectorXd delta, lambda;
  };
  void Gather(Set& set);
  void SetLoads(const Set& set);
  double Residual(const Set& set) const;
  int per_ = 1;  // rows per contact: 1 frictionless, 3 with friction
  std::vector<fem::PointForce> base_loads_;
  std::unique_ptr<fem::StaticNewtonSolver> newton_;
  std::unique_ptr<inverse::QuasiStaticLinearization> linearization_;
  inverse::ComplianceBlocks blocks_;
  Set set_;
  Eigen::VectorXd x_start_;  // positions where the step started (slips are measured from it)
};

/// Implicit Euler with Lagrangian contacts and Coulomb friction, one linearisation per step
/// [Duriez et al. 2006; SOFA's FreeMotionAnimationLoop with GenericConstraintSolver]:
///   1. free motion: the implicit-Euler step of fem::ImplicitEulerSolver (CHOLMOD) without
///      contact forces, x_free = x + h (v + A^-1 b);
///   2. detection at x_free with the shapes at the end of the step: every contact within
///      `proximity` is a normal row (gap g_free, m) and, with friction, two tangent rows (slip
///      of the object point relative to the rigid point over the step, m);
///   3. W = h^2 H A^-1 H^T for those rows, delta = W lambda + delta_free;
///   4. Coulomb non-smooth Gauss-Seidel (inverse::SolveCoulombPgs), warm-started from the
///      forces of the same contacts at the last step;
///   5. the step completed with the forces: dv = dv_free + h A^-1 H^T lambda (no new solve).
/// The forces act over the whole step (N); the gaps are linearised at x_free, so a contact that
/// starts within the step is held to within the curvature of the surfaces over one step.
class ContactEulerSolver final : public fem::SoftBodySolverComponent {
 public:
  PLIANT_LINK_LIST(LagrangianContactResponse, responses, "Contact sets of the body",
                   .required = true);
  PLIANT_FIELD(double, rayleighStiffness, 0.1, "s", "Rayleigh damping on the stiffness",
               .min = 0.0);
  PLIANT_FIELD(double, rayleighMass, 0.1, "1/s", "Rayleigh damping on the mass", .min = 0.0);
  PLIANT_FIELD(int, pgsIterations, 2000, "", "Gauss-Seidel sweep cap per step", .min = 1.0);
  PLIANT_FIELD(double, pgsTolerance, 1e-8, "",
               "Converged when the Coulomb residual is below this times |delta_free|_inf",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(bool, serialLibraries, true, "",
               "Run the BLAS and OpenMP under CHOLMOD on one thread during the step (as "
               "ContactStaticSolver's)");
  PLIANT_FIELD(std::string, status, "", "",
               "Output: converged, max_iterations or factorization_failed",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, iterations, 0, "", "Output: Gauss-Seidel sweeps of the last step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, residual, 0.0, "m", "Output: Coulomb residual of the last step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, activeContacts, 0, "", "Output: contacts pushing (lambda_n > 0)",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, slidingContacts, 0, "",
               "Output: pushing contacts whose friction is at the cone (sliding)",
               .kind = core::FieldKind::kOutput);

  void BwdInit() override;
  void Reset() override;
  void Solve(const core::StepContext& context) override;

 private:
  struct Last {
    int owner, rigid;
    std::array<int, 3> nodes;
    auto operator<=>(const Last&) const = default;
  };
  std::unique_ptr<inverse::ImplicitEulerLinearization> linearization_;
  double dt_ = 0;
  int per_ = 1;  // rows per contact: 1 frictionless, 3 with friction
  std::map<Last, Vec3> last_force_;  // force on the object of each contact at the last step
};

}  // namespace pliant::contact

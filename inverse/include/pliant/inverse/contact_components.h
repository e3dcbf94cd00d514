// Position-controlled fingertips in unilateral, frictionless contact with the object, solved
// with Lagrange multipliers on the inverse module's machinery (compliance.h, contact_pgs.h)
// [Duriez et al., IEEE TVCG 2006]: the forward counterpart of the inverse problem, for fingers
// that may lose contact.
//
// Fingertip i sits at `stroke_i` along its push direction d_i from the rest contact point; the
// gap g_i = d_i . (p_i(x) - p_i(rest)) - stroke_i >= 0 (the body cannot be behind the finger),
// its force lambda_i in [0, maxForce_i], and g_i lambda_i = 0. Each step iterates, quasi-
// statically: forward Newton under the forces lambda d, stop if the nonlinear gaps satisfy the
// complementarity conditions to `gapTolerance`, else linearise (g = W lambda + g_free at the new
// equilibrium) and solve the LCP by projected Gauss-Seidel (deterministic order), warm-started.
//
//   <FingertipContact name="thumb" index="272" stroke="0.002"/>
//   <LagrangianContactSolver topology="@grid" state="@dof" forceField="@fem" mass="@mass"
//                            constraints="@palm" contacts="@thumb @index"/>
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/inverse/compliance.h"
#include "pliant/inverse/constraint_rows.h"

namespace pliant::inverse {

/// A position-controlled fingertip touching a surface vertex.
class FingertipContact final : public core::Component {
 public:
  PLIANT_FIELD(int, index, 0, "", "Contact vertex (node index)", .required = true);
  PLIANT_FIELD(Vec3, direction, Vec3::Zero(), "",
               "Push direction (normalised); not set: minus the outward surface normal");
  PLIANT_FIELD(double, stroke, 0.0, "m",
               "Fingertip position along direction from the rest contact point (> 0: into the "
               "object); link it to a finger's motion");
  PLIANT_FIELD(double, maxForce, 1e30, "N", "Largest contact force (1e30: none)", .min = 0.0);
  PLIANT_FIELD(double, force, 0.0, "N", "Output: the contact force lambda (>= 0)",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, gap, 0.0, "m", "Output: the gap at the end of the step (>= 0)",
               .kind = core::FieldKind::kOutput);

  void Init() override;
};

/// The quasi-static contact solver (see the top of the file).
class LagrangianContactSolver final : public fem::SoftBodySolverComponent {
 public:
  PLIANT_LINK_LIST(FingertipContact, contacts, "The fingertips", .required = true);
  PLIANT_FIELD(int, maxIterations, 20, "", "Newton / linearise / PGS rounds per step", .min = 1.0);
  PLIANT_FIELD(double, gapTolerance, 1e-9, "m",
               "Converged when every complementarity condition holds to this distance",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(int, pgsIterations, 10000, "", "Gauss-Seidel sweep cap", .min = 1.0);
  PLIANT_FIELD(std::string, status, "", "",
               "Output: converged, max_iterations, newton_failed or factorization_failed",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, iterations, 0, "", "Output: rounds of the last step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, residual, 0.0, "m", "Output: complementarity residual of the last step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, activeContacts, 0, "", "Output: fingertips pushing (force > 0)",
               .kind = core::FieldKind::kOutput);

  void BwdInit() override;
  void Reset() override;
  void Solve(const core::StepContext& context) override;

 private:
  void SetLoads(const Eigen::VectorXd& lambda);
  ConstraintRows rows_;
  Eigen::VectorXd rest_, lambda_, lo_, hi_;
  std::vector<fem::PointForce> base_loads_;
  std::unique_ptr<fem::StaticNewtonSolver> newton_;
  std::unique_ptr<QuasiStaticLinearization> linearization_;
  ComplianceBlocks blocks_;
};

}  // namespace pliant::inverse

// Scene components of the inverse problem [Ficuciello et al. 2018, Sec. III], names after
// SOFA's SoftRobots.Inverse (ForcePointActuator, PositionEffector, QPInverseProblemSolver):
//
//   <ForcePointActuator name="thumb" index="12" maxForce="3" maxDisplacement="0.01"/>
//   <PositionEffector name="goal" indices="40 41" target="@../trajectory.position"/>
//   <InverseFemSolver name="fem" topology="@grid" state="@dof" forceField="@elastic" mass="@mass"
//                     constraints="@base" actuators="@thumb" effectors="@goal"/>
//   <QPInverseSolver name="qp" model="@fem"/>
//
// The work is split in two solvers so that each may run in its own sub-loop of a
// MultiRateAnimationLoop (the paper's FEM loop at a low rate, the QP loop at 600 Hz):
//
//  - InverseFemSolver (the FEM loop, quasi-static): takes the newest actuator forces lambda
//    published by the QP, solves the equilibrium with them (Newton, the fem module's
//    StaticNewtonSolver, point forces lambda d at the contacts), measures the linearisation
//    error |h_e(x_new) - (W_ea lambda + delta_e^free)| of the QP's prediction, then factorises
//    the tangent K(x_new) and publishes W_aa, W_ea, delta^free (compliance.h) through a
//    core::LatestValue.
//  - QPInverseSolver (the QP loop): on the newest W and delta^free and the current targets,
//    solves the QP of inverse_qp.h (the active-set QpSolver of qp.h, warm-started) and
//    publishes lambda and its prediction. The actuators' outputs (force, displacement) and the
//    effectors' error are written here.
//
// In one loop (DefaultAnimationLoop, or both in one sub-loop) put InverseFemSolver first: a
// step then applies the previous step's lambda and solves the QP for the next, so the state at
// the end of step k is the equilibrium under lambda_{k-1}. Repeated steps on a fixed target
// are Newton-like iterations on the nonlinear inverse problem.
//
// Quasi-statically (dynamics="quasiStatic", the default) the body must have no rigid-body modes
// (hold it with FixedConstraint, e.g. its base in the palm or on the table), else K is singular
// and the FEM solver reports `factorization_failed`. With dynamics="implicitEuler" each FEM
// update is one implicit-Euler step (h = the FEM loop's dt) under the forces the QP chose on
// W = h^2 H A^-1 H^T of that very step (ImplicitEulerLinearization), so the QP's prediction is
// where the step lands.
// Contacts (`contacts`, e.g. a table or the palm the object rests on, through the contact
// plugin's LagrangianContactResponse): each FEM update also detects the unilateral contacts
// (implicitEuler: at the free motion of the next step, with the shapes at its end;
// quasiStatic: at the new equilibrium), linearises them with the actuators (their rows among
// the compliance's right-hand sides) and publishes the contact blocks; the QP solves for the
// actuator and the contact forces together (contact_qp.h), and the next update applies both.
// If the QP has not solved on the newest linearisation (a threaded loop), the contact forces
// come from the contact LCP under the newest actuator forces. Contact rows are frictionless;
// rows on fixed nodes are dropped.
// Threads: with the QP loop in its own thread, the two solvers exchange data only through their
// LatestValue mailboxes. Every output of the actuators, effectors and QPInverseSolver is
// written by the QP loop (put them, the trajectory and their monitor in the QP's sub-loop: the
// threaded loop refuses field links across threads); InverseFemSolver writes only its own
// fields, the MechanicalObject and its contact sources' outputs. Components outside the sub-loops (a Snapshot at the root)
// may read them: the loop holds the QP thread meanwhile (MultiRateAnimationLoop::PauseFastLoop).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/core/latest_value.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/inverse/compliance.h"
#include "pliant/inverse/constraint_rows.h"
#include "pliant/inverse/contact_qp.h"
#include "pliant/inverse/contact_source.h"
#include "pliant/inverse/inverse_qp.h"
#include "pliant/inverse/qp.h"
#include "pliant/inverse/trajectory.h"

namespace pliant::inverse {

using core::FieldKind;

/// A fingertip: a force lambda (N) along a direction at a point of the object's surface.
class ForcePointActuator final : public core::Component {
 public:
  PLIANT_FIELD(int, index, -1, "", "Contact vertex (node index); or give triangle instead");
  PLIANT_FIELD(std::vector<int>, triangle, {}, "",
               "Contact triangle (3 node indices), the point given by barycentric; instead of "
               "index");
  PLIANT_FIELD(Vec3, barycentric, (Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3)), "",
               "Barycentric coordinates of the contact point in triangle (each >= 0, sum 1)");
  PLIANT_FIELD(Vec3, direction, Vec3::Zero(), "",
               "Direction of the force (normalised); not set: minus the outward surface normal "
               "at the contact (rest shape), so that lambda > 0 pushes into the object");
  PLIANT_FIELD(double, minForce, 0.0, "N", "Lower force bound (0: the fingertip only pushes)");
  PLIANT_FIELD(double, maxForce, 1e30, "N", "Upper force bound (1e30: none)");
  PLIANT_FIELD(double, minDisplacement, -1e30, "m",
               "Lower bound of the stroke: displacement of the contact point along direction "
               "from its rest position (-1e30: none)");
  PLIANT_FIELD(double, maxDisplacement, 1e30, "m", "Upper bound of the stroke (1e30: none)");
  PLIANT_FIELD(double, maxForceVariation, 0.0, "N",
               "Largest change of the force per QP step (0: no limit)", .min = 0.0);
  PLIANT_FIELD(double, maxDisplacementVariation, 0.0, "m",
               "Largest change of the stroke per QP step (0: no limit)", .min = 0.0);
  PLIANT_FIELD(double, force, 0.0, "N", "Output: lambda, the force of the last QP solve",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, displacement, 0.0, "m",
               "Output: the stroke W_aa lambda + delta_a^free - h_a(rest) predicted by the QP",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(Vec3, appliedDirection, Vec3::Zero(), "",
               "Output: the unit force direction used (after init)", .kind = FieldKind::kOutput);

  void Init() override;
  ActuatorLimits Limits() const;
};

/// Control points of the object that should reach target positions.
class PositionEffector final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<int>, indices, {}, "", "Effector vertices (node indices)",
               .required = true);
  PLIANT_FIELD(std::vector<Vec3>, target, {}, "m",
               "Target position of each effector vertex (one per index); link e.g. a "
               "TargetTrajectory's position", .required = true);
  PLIANT_FIELD(Vec3, weight, Vec3(1, 1, 1), "",
               "Weight of each world axis x y z in the objective; 0: the axis is not controlled",
               .min = 0.0);
  PLIANT_FIELD(std::vector<Vec3>, position, {}, "m",
               "Output: positions of the effector vertices at the last FEM equilibrium (written "
               "by the QP loop)", .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, error, {}, "m",
               "Output: position - target on the controlled axes (QP loop)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, errorNorm, 0.0, "m", "Output: largest |error| over the vertices",
               .kind = FieldKind::kOutput);

  void Init() override;
};

/// Waypoints linearly interpolated in time (trajectory.h), from the scene or a CSV file.
class TargetTrajectory final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<double>, times, {}, "s", "Waypoint times, increasing");
  PLIANT_FIELD(std::vector<Vec3>, waypoints, {}, "m",
               "The points of every waypoint, time-major: points per waypoint x times values");
  PLIANT_FIELD(int, points, 1, "", "Points per waypoint (e.g. one per effector vertex)",
               .min = 1.0);
  PLIANT_FIELD(std::string, filename, "", "",
               "CSV file 't, x0, y0, z0, x1, ...' per line (relative to the scene file's "
               "folder), instead of times and waypoints");
  PLIANT_FIELD(std::vector<Vec3>, position, {}, "m",
               "Output: the target at the end of the current step (a plain field: anything may "
               "set it between steps)", .kind = FieldKind::kOutput);

  void Init() override;
  void Reinit() override { Init(); }
  void Reset() override;
  void OnBeginStep(const core::StepContext& context) override;
  const Waypoints& waypoints_data() const { return waypoints_; }

 private:
  Waypoints waypoints_;
};

/// What the FEM loop hands to the QP loop.
struct FemSnapshot {
  ComplianceBlocks blocks;
  ContactBlocks contacts;  ///< the unilateral contact rows found at this linearisation
  std::vector<std::vector<Vec3>> effector_positions;  ///< per effector, per vertex (m)
  double linearization_error = 0;                     ///< m, of the forward solve just done
};

/// What the QP loop hands to the FEM loop.
struct InverseCommand {
  Eigen::VectorXd lambda;      ///< na (N)
  Eigen::VectorXd prediction;  ///< ne, W_ea lambda + delta_e^free (m), empty: none
  std::uint64_t fem_step = 0;  ///< the compliance it was computed on
  Eigen::VectorXd contact_lambda;  ///< nc, that compliance's contact forces (N), >= 0
};

/// The mechanics the compliance W linearises (compliance.h).
PLIANT_ENUM(InverseDynamics, quasiStatic, implicitEuler);

/// The FEM loop of the inverse problem (see the top of the file).
class InverseFemSolver final : public fem::SoftBodySolverComponent {
 public:
  PLIANT_LINK_LIST(ForcePointActuator, actuators, "The actuators (fingertips)", .required = true);
  PLIANT_LINK_LIST(PositionEffector, effectors, "The effectors (controlled points)",
                   .required = true);
  PLIANT_LINK_LIST(UnilateralContactSource, contacts,
                   "Unilateral contacts of the object with rigid shapes (e.g. the contact "
                   "plugin's LagrangianContactResponse on a table or the palm): their normal "
                   "forces are unknowns of the QP beside the actuators' (contact_qp.h)");
  PLIANT_FIELD(InverseDynamics, dynamics, InverseDynamics::quasiStatic, "",
               "quasiStatic: each update is the equilibrium under the forces (Newton), W = H "
               "K^-1 H^T; implicitEuler: each update is one step of fem::ImplicitEulerSolver "
               "(EulerImplicitSolver's scheme, h = this solver's loop dt) with the forces "
               "acting during it, W = h^2 H A^-1 H^T, A = (1 + h a_m) M + h (h + a_k) K");
  PLIANT_FIELD(double, rayleighStiffness, 0.1, "s",
               "implicitEuler: Rayleigh damping on the stiffness a_k (as EulerImplicitSolver)",
               .min = 0.0);
  PLIANT_FIELD(double, rayleighMass, 0.1, "1/s",
               "implicitEuler: Rayleigh damping on the mass a_m (as EulerImplicitSolver)",
               .min = 0.0);
  PLIANT_FIELD(int, maxIterations, 30, "", "Newton iteration cap of the forward solve",
               .min = 1.0);
  PLIANT_FIELD(double, forceTolerance, 1e-10, "",
               "Newton: converged when |f| <= this * max(|f_ext|, |f0|)", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(double, displacementTolerance, 1e-10, "",
               "Newton: and |dx|_inf <= this * bounding-box diagonal", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(fem::TangentOption, tangent, fem::TangentOption::exact, "",
               "Tangent of Newton and of the compliance: exact or corotational");
  PLIANT_FIELD(fem::LinearSolverOption, linearSolver, fem::LinearSolverOption::factor_pcg, "",
               "Linear solver of the forward Newton solve: factor_pcg (CG preconditioned by "
               "the last CHOLMOD factor: the forces change little between updates), cholmod "
               "(refactorised every iteration) or cg; the compliance always uses a fresh factor");
  PLIANT_FIELD(int, blasThreads, 1, "",
               "Threads of the BLAS under CHOLMOD (OpenBLAS), set at init for the whole process; "
               "the supernodes of these meshes are small and more threads only oversubscribe "
               "(300 ms instead of 30 ms per update on a loaded machine); 0: leave as is",
               .min = 0.0, .max = 256.0);
  PLIANT_FIELD(std::string, status, "", "",
               "Output: the forward solve's Newton status (converged, max_iterations, ...; "
               "implicitEuler: stepped), or factorization_failed when K (A) is not positive "
               "definite", .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, newtonIterations, 0, "", "Output: Newton iterations of the last solve",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, linearizationError, 0.0, "m",
               "Output: largest distance between an effector vertex after the forward solve and "
               "the QP's linear prediction for the applied lambda (controlled axes)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, factorSeconds, 0.0, "s",
               "Output: forces, tangent assembly and CHOLMOD factorisation of the last update",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, complianceSeconds, 0.0, "s",
               "Output: the compliance solves and W of the last update",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, newtonSeconds, 0.0, "s",
               "Output: the forward Newton solve (implicitEuler: the step)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, updates, 0, "", "Output: compliance updates published",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, contactRows, 0, "",
               "Output: contact rows found at the last linearisation (contacts)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, pushingContacts, 0, "", "Output: contact rows pushing during the last update",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(bool, lcpContactForces, false, "",
               "Output: the last update's contact forces came from the contact LCP under the "
               "QP's actuator forces (the QP had not solved on that linearisation yet), not "
               "from the QP", .kind = FieldKind::kOutput);

  void Init() override;
  void BwdInit() override;
  void Reset() override;
  void Solve(const core::StepContext& context) override;

  // For the QP loop (constant after init).
  const ConstraintRows& actuator_rows() const { return actuator_rows_; }
  const ConstraintRows& effector_rows() const { return effector_rows_; }
  const Eigen::VectorXd& actuator_rest() const { return actuator_rest_; }
  /// Row r of effector_rows() is axis row_axis()[r] of vertex row_point()[r] of effector
  /// row_effector()[r].
  const std::vector<int>& row_effector() const { return row_effector_; }
  const std::vector<int>& row_point() const { return row_point_; }
  const std::vector<int>& row_axis() const { return row_axis_; }
  /// The mailboxes between the two loops.
  core::LatestValue<FemSnapshot>& compliance() { return compliance_; }
  core::LatestValue<InverseCommand>& command() { return command_; }

 private:
  ConstraintRows actuator_rows_, effector_rows_;
  Eigen::VectorXd actuator_rest_;
  std::vector<int> row_effector_, row_point_, row_axis_;
  std::vector<fem::PointForce> base_loads_;
  std::unique_ptr<fem::StaticNewtonSolver> newton_;
  std::unique_ptr<QuasiStaticLinearization> linearization_;
  void SolveImplicitEuler(const core::StepContext& context);
  /// Contact rows at x with the shapes at `time`: contact_rows_, contact_offset_, ...
  void DetectContacts(const Eigen::VectorXd& x, double time);
  /// snapshot_.blocks and snapshot_.contacts from the blocks of actuators and contact rows.
  void SplitBlocks(const ComplianceBlocks& all);
  /// The implicit-Euler linearisation of the next step (ending at `time`), contacts included.
  bool LinearizeEuler(double time);
  /// The contact forces for applied_: the QP's if it solved on the held linearisation, else
  /// the contact LCP's under applied_.lambda.
  Eigen::VectorXd AppliedContactForces();
  void ReportContacts(const Eigen::VectorXd& lambda_c, double time);
  void MeasureEffectors();  // snapshot_.effector_positions and linearizationError from sim_.x
  bool Publish(bool ok);    // publishes snapshot_ (false: goes invalid)
  std::unique_ptr<ImplicitEulerLinearization> euler_;
  double euler_dt_ = 0;
  bool euler_linearized_ = false;  // euler_ holds the linearisation at the current state
  core::LatestValue<FemSnapshot> compliance_;
  core::LatestValue<InverseCommand> command_;
  std::uint64_t command_seen_ = 0;
  InverseCommand applied_;
  FemSnapshot snapshot_;
  // The contact rows of the held linearisation: g = h_c(x) - contact_offset_ (m).
  ConstraintRows contact_rows_;
  std::vector<int> contact_source_;  // per row, the index in contacts
  Eigen::VectorXd contact_offset_;
  std::vector<int> kept_;            // the rows of contact_rows_ in the problem (not fixed)
  ConstraintRows held_rows_;         // those rows
  std::vector<UnilateralContactSource::Found> found_;
  std::uint64_t linearized_step_ = 0;  // fem_step of the held linearisation (0: unpublished)
  ComplianceBlocks all_blocks_;        // actuators and contact rows together
};

/// The QP loop of the inverse problem (see the top of the file and inverse_qp.h).
class QPInverseSolver final : public core::Component, public core::Solver {
 public:
  PLIANT_LINK(InverseFemSolver, model, "The FEM loop whose compliance this QP uses",
              .required = true);
  PLIANT_FIELD(double, epsilon, 0.0, "",
               "Weight of the actuation energy 1/2 lambda^T W_aa lambda against the effector "
               "error (0: none)", .min = 0.0);
  PLIANT_FIELD(int, maxIterations, 200, "", "QP working-set changes cap", .min = 1.0);
  PLIANT_FIELD(int, contactIterations, 30, "",
               "With contacts: cap on the QP solves of the outer contact-set iteration",
               .min = 1.0);
  PLIANT_FIELD(std::string, status, "", "",
               "Output: optimal, infeasible_relaxed, unbounded, max_iterations, invalid_problem "
               "(QpStatusName), or waiting (no compliance published yet); with contacts also "
               "contact_not_converged (the contact-set iteration hit its cap)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, contactRounds, 0, "",
               "Output: QP solves of the last contact-set iteration (1 without contacts)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, touchingContacts, 0, "",
               "Output: contact rows in the final contact set (held at g = 0)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, complementarity, 0.0, "m",
               "Output: largest violation of 0 <= lambda_c _|_ g >= 0 in the QP's prediction",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, qpIterations, 0, "", "Output: iterations of the last QP",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, qpSeconds, 0.0, "s", "Output: time of the last QP solve",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, residual, 0.0, "m",
               "Output: predicted remaining effector error sqrt(sum q_i (W_ea lambda + "
               "delta_e^free - p_des)_i^2)", .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<double>, lambda, {}, "N", "Output: the actuator forces, in link order",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<double>, delta, {}, "m",
               "Output: the actuator strokes predicted by eq. 5, in link order",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, solves, 0, "", "Output: QP solves so far", .kind = FieldKind::kOutput);
  PLIANT_FIELD(double, linearizationError, 0.0, "m",
               "Output: the FEM loop's linearizationError of its last update (copied here, so "
               "that the QP loop's thread can monitor it)", .kind = FieldKind::kOutput);
  PLIANT_FIELD(int, femUpdate, 0, "",
               "Output: which FEM update (1, 2, ...) the last QP used", .kind = FieldKind::kOutput);

  void Init() override;
  void BwdInit() override;
  void Reset() override;
  void Solve(const core::StepContext& context) override;

 private:
  void Prepare();
  void SetStatus(std::string_view name);
  bool prepared_ = false;
  FemSnapshot snapshot_;
  std::uint64_t seen_ = 0;
  QpSolver qp_;
  InverseQpInput input_;
  // Kept between ticks so that a steady-state tick allocates nothing.
  QpProblem problem_;
  InverseQpWorkspace qp_workspace_;
  QpResult result_;
  InversePrediction prediction_;
  InverseCommand command_out_;
  Eigen::VectorXd lambda_prev_, stroke_prev_;
  bool have_previous_ = false;
  std::vector<char> touching_;        // the last contact set, on linearisation touching_step_
  std::uint64_t touching_step_ = 0;
  ContactQpResult contact_result_;
};

}  // namespace pliant::inverse

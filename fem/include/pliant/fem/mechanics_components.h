// Scene components of the FEM mechanics: grid topologies, the state, the force field, masses,
// constraints, loads, the table contact, and the two solvers that step them. SOFA's names and
// semantics (docs/fem.md), but every dependency is an explicit link resolved at init:
//
//   <RegularGridTopology name="grid" n="8 26 8" min="-5 0 -5" max="5 40 5"/>
//   <MechanicalObject name="dof"/>
//   <TetrahedronFEMForceField name="fem" youngModulus="1000" poissonRatio="0.4" method="large"/>
//   <DiagonalMass name="mass" massDensity="0.2"/>
//   <BoxROI name="box" position="@grid.position" box="-6 -1 -6 6 0.1 6"/>
//   <FixedConstraint name="fixed" indices="@box.indices"/>
//   <EulerImplicitSolver topology="@grid" state="@dof" forceField="@fem" mass="@mass"
//                        constraints="@fixed" rayleighStiffness="0.1" rayleighMass="0.1"/>
//
// The solvers build the library's SoftBody in BwdInit (after every component's Init) and copy
// the MechanicalObject's state in and out at each step, so Reset and API edits of the state
// are honoured. A step never throws; a failed linear solve marks the solver invalid.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/fem/implicit_euler.h"
#include "pliant/fem/mesh_components.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::fem {

PLIANT_ENUM(FemMethodOption, small, large, polar, svd);
PLIANT_ENUM(LinearSolverOption, cg, cholmod, factor_pcg);
PLIANT_ENUM(TangentOption, exact, corotational);
PLIANT_ENUM(MaterialOption, corotated, stvenant_kirchhoff);

/// SOFA's RegularGridTopology + Hexa2TetraTopologicalMapping (swapping): see regular_grid.h.
class RegularGridTopology final : public VolumeMeshComponent {
 public:
  PLIANT_FIELD(std::vector<int>, n, (std::vector<int>{2, 2, 2}), "",
               "Number of nodes along x, y, z (3 values, each >= 2)");
  PLIANT_FIELD(Vec3, min, Vec3::Zero(), "m", "Lower corner of the grid");
  PLIANT_FIELD(Vec3, max, Vec3::Ones(), "m", "Upper corner of the grid");
  void Init() override;
};

/// SOFA's CylinderGridTopology + Hexa2TetraTopologicalMapping (swapping).
class CylinderGridTopology final : public VolumeMeshComponent {
 public:
  PLIANT_FIELD(std::vector<int>, n, (std::vector<int>{3, 3, 3}), "",
               "Number of nodes across the section (x, y) and along the axis (3 values, >= 2)");
  PLIANT_FIELD(Vec3, center, Vec3::Zero(), "m", "Centre of the first end face");
  PLIANT_FIELD(Vec3, axis, Vec3::UnitZ(), "", "Direction of the cylinder axis");
  PLIANT_FIELD(double, radius, 1.0, "m", "Radius", .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, length, 1.0, "m", "Length along the axis", .min = 0.0, .min_open = true);
  void Init() override;
};

/// Positions and velocities of the nodes: the state a solver steps.
class MechanicalObject final : public core::Component, public core::StateContainer {
 public:
  PLIANT_FIELD(std::vector<Vec3>, position, {}, "m",
               "Node positions (state); default: the rest positions of the solver's topology",
               .kind = core::FieldKind::kState);
  PLIANT_FIELD(std::vector<Vec3>, velocity, {}, "m/s", "Node velocities (state); default: zero",
               .kind = core::FieldKind::kState);
  std::span<const Eigen::Vector3d> CurrentPositions() const override { return position.value(); }
  bool SetCurrentPositions(std::span<const Eigen::Vector3d> p) override {
    position.set(std::vector<Vec3>(p.begin(), p.end()));
    return true;
  }
};

/// Tetrahedra of the mesh's order: corotated linear elasticity (small, large = SOFA's QR frame,
/// polar, svd) or a hyperelastic law (HyperelasticTetFem).
class TetrahedronFEMForceField final : public core::Component {
 public:
  PLIANT_FIELD(double, youngModulus, 1000.0, "Pa", "Young's modulus E", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(std::vector<double>, youngModulusPerElement, {}, "Pa",
               "Optional: one Young's modulus per tetrahedron (replaces youngModulus)");
  PLIANT_FIELD(double, poissonRatio, 0.4, "", "Poisson's ratio nu", .min = -1.0, .max = 0.5,
               .min_open = true, .max_open = true);
  PLIANT_FIELD(FemMethodOption, method, FemMethodOption::large, "",
               "Element rotation: small (none), large (SOFA's QR frame), polar, svd "
               "(handles inverted elements); for material corotated");
  PLIANT_FIELD(MaterialOption, material, MaterialOption::corotated, "",
               "Constitutive law: corotated (linear elasticity in the element's rotated frame, "
               "SOFA's TetrahedronFEMForceField) or stvenant_kirchhoff (second Piola-Kirchhoff "
               "stress linear in the Green-Lagrange strain, CalculiX's *ELASTIC under NLGEOM; "
               "total Lagrangian, exact tangent)");
  PLIANT_FIELD(int, invertedElements, 0, "", "Output: elements with det F <= 0 at the last step",
               .kind = core::FieldKind::kOutput);
  TetFemParameters Parameters() const;
};

/// A lumped mass: something that gives one mass per node.
class MassComponent : public core::Component {
 public:
  virtual Eigen::VectorXd NodeMasses(const TetMesh& mesh) const = 0;
};

/// SOFA's DiagonalMass with massDensity: density * volume / 4 to each vertex of a tetrahedron.
class DiagonalMass final : public MassComponent {
 public:
  PLIANT_FIELD(double, massDensity, 1.0, "kg/m^3", "Mass density", .min = 0.0, .min_open = true);
  Eigen::VectorXd NodeMasses(const TetMesh& mesh) const override;
};

/// SOFA's UniformMass with totalMass: the same mass on every node.
class UniformMass final : public MassComponent {
 public:
  PLIANT_FIELD(double, totalMass, 1.0, "kg", "Total mass, shared equally by the nodes", .min = 0.0,
               .min_open = true);
  Eigen::VectorXd NodeMasses(const TetMesh& mesh) const override;
};

/// Indices of the points inside an axis-aligned box (closed).
class BoxROI final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<Vec3>, position, {}, "m", "Points to select from (link a topology)",
               .required = true);
  PLIANT_FIELD(std::vector<double>, box, {}, "m", "xmin ymin zmin xmax ymax zmax",
               .required = true);
  PLIANT_FIELD(std::vector<int>, indices, {}, "", "Output: indices of the points in the box",
               .kind = core::FieldKind::kOutput);
  void Init() override;
  void Reinit() override { Init(); }
};

/// Nodes held at their current positions (SOFA's FixedProjectiveConstraint).
class FixedConstraint final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<int>, indices, {}, "", "Fixed node indices");
};

/// Nodes held along some axes only (SOFA's PartialFixedProjectiveConstraint).
class PartialFixedConstraint final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<int>, indices, {}, "", "Constrained node indices");
  PLIANT_FIELD(Vec3, fixedDirections, Vec3(1, 1, 1), "",
               "1 for each world axis (x y z) held, 0 for free, e.g. \"1 1 0\"");
};

/// Constant forces on nodes.
class ConstantForceField final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<int>, indices, {}, "", "Loaded node indices");
  PLIANT_FIELD(std::vector<Vec3>, forces, {}, "N",
               "One force per index, or a single force applied to every index");
  std::vector<PointForce> Forces(int num_nodes) const;
};

/// The rigid table: a frictionless unilateral penalty plane normal . p >= offset.
class PlaneContact final : public core::Component {
 public:
  PLIANT_FIELD(Vec3, normal, Vec3::UnitZ(), "", "Outward normal of the table (normalised)");
  PLIANT_FIELD(double, offset, 0.0, "m", "Plane position: normal . p = offset");
  PLIANT_FIELD(double, stiffness, 1e4, "N/m", "Penalty stiffness per node", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(Vec3, contactForce, Vec3::Zero(), "N", "Output: total force of the table",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, contacts, 0, "", "Output: nodes on or below the plane",
               .kind = core::FieldKind::kOutput);
};

/// A component whose forces enter a solver's body, inside its tangent (a contact response of
/// plugins/contact): see body_interaction.h. Linked by the solvers' `interactions` field.
class BodyInteractionComponent : public core::Component, public BodyInteraction {
 public:
  /// Called by the solver once its body is built (BwdInit). Throws core::InputError if the
  /// interaction does not fit the body (e.g. a surface of another mesh).
  virtual void Attach(const SoftBody& body) = 0;
};

/// The solver options of the XML fields, for other modules' solver components.
LinearSolverKind ToLinearSolverKind(LinearSolverOption option);
TangentKind ToTangentKind(TangentOption option);

/// What both solvers link to and how they build the SoftBody.
class SoftBodySolverComponent : public core::Component, public core::Solver {
 public:
  PLIANT_LINK(VolumeMeshComponent, topology, "Mesh (rest shape and tetrahedra)", .required = true);
  PLIANT_LINK(MechanicalObject, state, "State to step", .required = true);
  PLIANT_LINK(TetrahedronFEMForceField, forceField, "Elastic force field", .required = true);
  PLIANT_LINK(MassComponent, mass, "Mass (DiagonalMass or UniformMass)", .required = true);
  PLIANT_LINK_LIST(FixedConstraint, constraints, "Fixed-node constraints");
  PLIANT_LINK_LIST(PartialFixedConstraint, partialConstraints, "Per-axis node constraints");
  PLIANT_LINK_LIST(ConstantForceField, forces, "Constant nodal loads");
  PLIANT_LINK(PlaneContact, contact, "Optional table contact");
  PLIANT_LINK_LIST(BodyInteractionComponent, interactions,
                   "Forces of other modules evaluated with the body's (contact responses)");
  PLIANT_FIELD(bool, useGravity, true, "", "Apply the node's gravity through the mass");

  void BwdInit() override;

 protected:
  void CopyStateIn();
  void CopyStateOut();
  std::unique_ptr<SoftBody> body_;
  SoftBodyState sim_;
};

/// SOFA's EulerImplicitSolver (+ its linear solver): see implicit_euler.h.
class EulerImplicitSolver final : public SoftBodySolverComponent {
 public:
  PLIANT_FIELD(double, rayleighStiffness, 0.1, "s", "Rayleigh damping on the stiffness",
               .min = 0.0);
  PLIANT_FIELD(double, rayleighMass, 0.1, "1/s", "Rayleigh damping on the mass", .min = 0.0);
  PLIANT_FIELD(LinearSolverOption, linearSolver, LinearSolverOption::cg, "",
               "cg (SOFA's CGLinearSolver), cholmod (refactorised each step), factor_pcg (CG "
               "preconditioned by the last CHOLMOD factor)");
  PLIANT_FIELD(int, iterations, 25, "", "CG: maximum iterations", .min = 1.0);
  PLIANT_FIELD(double, tolerance, 1e-9, "", "CG: stop when |r|^2 / |b|^2 <= tolerance (SOFA's)",
               .min = 0.0);
  PLIANT_FIELD(double, threshold, 1e-9, "", "CG: smallest accepted p^T A p", .min = 0.0);
  PLIANT_FIELD(int, refactorIterations, 8, "",
               "factor_pcg: refactorise once CG needs this many iterations", .min = 1.0);
  PLIANT_FIELD(int, threads, 1, "",
               "cg: threads for the element pass and the matrix products (0: one per core); "
               "same result for any count; use > 1 only on an idle machine", .min = 0.0,
               .max = 256.0);
  PLIANT_FIELD(int, linearIterations, 0, "", "Output: CG iterations of the last step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, refactorizations, 0, "", "Output: CHOLMOD factorisations so far",
               .kind = core::FieldKind::kOutput);

  void Solve(const core::StepContext& context) override;

 private:
  std::unique_ptr<ImplicitEulerSolver> solver_;
  double dt_ = 0;
};

/// Quasi-static Newton-Raphson: see static_newton.h. Each step solves for equilibrium.
class StaticSolver final : public SoftBodySolverComponent {
 public:
  PLIANT_FIELD(int, maxIterations, 30, "", "Newton iteration cap", .min = 1.0);
  PLIANT_FIELD(double, forceTolerance, 1e-8, "", "Converged when |f| <= this * max(|f_ext|, |f0|)",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, displacementTolerance, 1e-8, "",
               "and |dx|_inf <= this * bounding-box diagonal", .min = 0.0, .min_open = true);
  PLIANT_FIELD(bool, lineSearch, true, "", "Backtracking line search (energy, or |f| for large)");
  PLIANT_FIELD(TangentOption, tangent, TangentOption::exact, "",
               "exact (consistent, polar/svd/small) or corotational (R K R^T)");
  PLIANT_FIELD(LinearSolverOption, linearSolver, LinearSolverOption::cholmod, "",
               "cholmod, factor_pcg (last factor as CG preconditioner) or cg (Jacobi)");
  PLIANT_FIELD(std::string, status, "", "",
               "Output: converged, max_iterations, linear_solver_failed or diverged",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, newtonIterations, 0, "", "Output: iterations of the last solve",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, residual, 0.0, "", "Output: |f| / F_ref at the end of the last solve",
               .kind = core::FieldKind::kOutput);

  void Solve(const core::StepContext& context) override;

 private:
  std::unique_ptr<StaticNewtonSolver> solver_;
};

}  // namespace pliant::fem

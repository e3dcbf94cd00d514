// Scene components of the calibration plugin (`<RequiredPlugin name="calibration"/>`):
//
//  - DiscLoad: a measured point load spread as a uniform traction over a disc of the surface
//    around the reported vertex (a real indenter has a footprint; a pure point load makes the
//    local displacement depend on the mesh). Its outputs feed a ConstantForceField:
//      <DiscLoad name="spread" position="@loader.position" triangles="@loader.triangles"
//                nodes="57" loads="0 0 -1.2" radius="0.005"/>
//      <ConstantForceField name="load" indices="@spread.indices" forces="@spread.forces"/>
//    Each load F at node c becomes the consistent nodal loads of a uniform traction over the
//    part of the surface within `radius` of c, on the triangles whose normal is within 60
//    degrees of c's vertex normal: f_i = F int_disc N_i dA / area(disc), N_i the linear shape
//    functions of each surface triangle, integrated on a sub-triangle grid finer than r / 16.
//    It does not depend on how many nodes a coarse mesh puts inside the disc (there may be
//    none but c). radius = 0 is the point load at c.
//
//  - CalibrationSolver: the quasi-static Newton equilibrium of StaticSolver (fem/static_newton.h:
//    K(x_k) dx = f(x_k), exact tangent, energy line search [Wriggers, Nonlinear FEM, ch. 5])
//    made for repeated evaluation with changing parameters: before each solve it checks the
//    version of every parameter field of the components it links (force field, mass, loads,
//    constraints, contact, topology) and of the gravity, and rebuilds the SoftBody when one
//    changed (so Scene::SetField("object/fem.youngModulus", ...) is honoured, for any field of
//    those components; a change of the force field's youngModulus, poissonRatio or
//    youngModulusPerElement alone is applied in place, SoftBody::SetMaterial, the common case
//    of a calibration); the CHOLMOD symbolic analysis is kept across rebuilds (same pattern),
//    and each solve starts from the last equilibrium in the MechanicalObject (warm start).
//    The increment test looks at the next Newton step, estimated at the last one's rate
//    (estimateIncrement; StaticNewtonOptions::estimate_next_increment): 10 % fewer iterations.
//    A failed solve never throws: status says why and the component is marked invalid; so is
//    a St Venant-Kirchhoff equilibrium with inverted elements.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <memory>
#include <tuple>
#include <vector>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/linear_solvers.h"
#include "pliant/fem/mechanics_components.h"

namespace pliant::calibration {

class DiscLoad final : public core::Component {
 public:
  PLIANT_FIELD(std::vector<fem::Vec3>, position, {}, "m",
               "Rest positions of the mesh nodes (link the loader's position)", .required = true);
  PLIANT_FIELD(std::vector<fem::Triangle>, triangles, {}, "",
               "Surface triangles of the mesh (link the loader's triangles)", .required = true);
  PLIANT_FIELD(std::vector<int>, nodes, {}, "", "Node index (0-based) of each measured load");
  PLIANT_FIELD(std::vector<fem::Vec3>, loads, {}, "N", "One force per node, world frame");
  PLIANT_FIELD(double, radius, 0.0, "m",
               "Radius of the disc each load is spread over (0: a point load at the node)",
               .min = 0.0);
  PLIANT_FIELD(std::vector<int>, indices, {}, "", "Output: loaded node indices",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(std::vector<fem::Vec3>, forces, {}, "N", "Output: one force per index",
               .kind = core::FieldKind::kOutput);

  void Init() override;
  void Reinit() override { Init(); }
};

class CalibrationSolver final : public fem::SoftBodySolverComponent {
 public:
  PLIANT_FIELD(int, maxIterations, 30, "", "Newton iteration cap", .min = 1.0);
  PLIANT_FIELD(double, forceTolerance, 1e-9, "",
               "Converged when |f| <= this * max(|f_ext|, |f(x_0)|)", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(double, displacementTolerance, 1e-9, "",
               "and |dx|_inf <= this * rest bounding-box diagonal", .min = 0.0, .min_open = true);
  PLIANT_FIELD(bool, warmStart, true, "",
               "Start each solve from the last equilibrium (false: from the rest shape)");
  PLIANT_FIELD(bool, estimateIncrement, true, "",
               "Converged when the next Newton step, estimated at the last step's rate, is "
               "below displacementTolerance (saves the step that only confirms it; false: the "
               "last step itself must be)");
  PLIANT_FIELD(fem::LinearSolverOption, linearSolver, fem::LinearSolverOption::factor_pcg, "",
               "Newton's linear solves: factor_pcg (CG preconditioned by the last CHOLMOD "
               "factor, kept across evaluations: nearby parameters change K little), cholmod "
               "(refactorised every iteration) or cg (Jacobi)");
  PLIANT_FIELD(std::string, status, "", "",
               "Output: converged, max_iterations, linear_solver_failed, diverged, "
               "inverted_elements (St Venant-Kirchhoff converged to a state with det F <= 0 "
               "somewhere: its spurious inverted branch) or bad_model",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, newtonIterations, 0, "", "Output: Newton iterations of the last solve",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, residual, 0.0, "", "Output: |f| / F_ref at the end of the last solve",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, rebuilds, 0, "", "Output: model rebuilds after a parameter changed",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, materialUpdates, 0, "",
               "Output: changes of the force field's moduli / Poisson ratio only, applied to "
               "the model in place (no rebuild)",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, analyses, 0, "", "Output: CHOLMOD symbolic analyses so far",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, factorizations, 0, "", "Output: CHOLMOD numeric factorisations so far",
               .kind = core::FieldKind::kOutput);

  void BwdInit() override;
  void Solve(const core::StepContext& context) override;

 private:
  void Watch();
  bool ModelChanged() const;
  bool OnlyMaterialChanged() const;
  void Rebuild();
  std::vector<std::pair<const core::BaseField*, std::uint64_t>> watched_;
  fem::Vec3 gravity_ = fem::Vec3::Zero();
  // Rebound to each rebuilt body: keeps the CHOLMOD analysis and the last factor.
  std::unique_ptr<fem::StaticNewtonSolver> newton_;
  std::tuple<int, double, double, fem::LinearSolverKind, bool> newton_key_;  // its options
};

}  // namespace pliant::calibration

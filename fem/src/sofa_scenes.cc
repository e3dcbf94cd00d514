#include "pliant/fem/sofa_scenes.h"

#include "pliant/fem/boundary_conditions.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/regular_grid.h"

namespace pliant::fem {
namespace {

SofaScene Finish(TetMesh mesh, FemMethod method, const Vec3& gravity, const Vec3& box_min,
                 const Vec3& box_max, const Vec3& tracked) {
  SofaScene s;
  s.mesh = std::move(mesh);
  TetFemParameters fem;
  fem.young_modulus = 1000;
  fem.poisson_ratio = 0.4;
  fem.method = method;
  s.body = std::make_unique<SoftBody>(s.mesh, fem, LumpedMassFromDensity(s.mesh, 0.2));
  s.body->SetGravity(gravity);
  s.body->SetFixedNodes(SelectNodesInBox(s.mesh.points, box_min, box_max));
  for (size_t i = 0; i < s.mesh.points.size(); ++i)
    if ((s.mesh.points[i] - tracked).norm() < 1e-9) s.tracked_node = static_cast<int>(i);
  s.euler.dt = 0.01;
  s.euler.rayleigh_stiffness = 0.1;
  s.euler.rayleigh_mass = 0.1;
  return s;
}

}  // namespace

SofaScene MakeSofaCantilever(FemMethod method) {
  SofaScene s = Finish(MakeRegularGridTetMesh({8, 26, 8}, {-5, 0, -5}, {5, 40, 5}), method,
                       {0, 0, -9}, {-6, -1, -6}, {6, 0.1, 6}, {5, 40, 5});
  s.euler.linear_solver = LinearSolverKind::kCg;
  return s;
}

SofaScene MakeSofaCylinder(FemMethod method) {
  SofaScene s = Finish(MakeCylinderGridTetMesh({9, 9, 27}, Vec3::Zero(), Vec3::UnitZ(), 5, 40),
                       method, {0, -9, 0}, {-6, -6, -1}, {6, 6, 0.1}, {0, 5, 40});
  s.euler.linear_solver = LinearSolverKind::kFactorPcg;
  return s;
}

}  // namespace pliant::fem

// Detection between the S5FH's link meshes (its 23 CAD meshes, posed half-closed) and a
// deforming object of about 3,000 boundary triangles held between the fingertips: the
// surface refit, the broad phase and the narrow phase with contact generation, per FEM tick.
// Target: < 2 ms on one core, with a 1 mm margin and the default 2 mm largest penetration.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

#include <Eigen/Eigenvalues>

#include "pliant/contact/collision.h"
#include "pliant/fem/cylinder_mesh.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/hand/kinematics.h"
#include "pliant/hand/s5fh.h"

namespace pliant::contact {
namespace {

struct HandScene {
  CollisionWorld world;
  std::vector<Vec3> rest;  // object nodes
  Vec3 centre, axis;
  int triangles = 0, rigid_triangles = 0;
};

HandScene& Scene() {
  static HandScene* scene = [] {
    auto* s = new HandScene;
    const hand::HandModel model =
        hand::s5fh::Load((std::filesystem::path(PLIANT_SOURCE_DIR) / "hand/data/s5fh").string());
    hand::KinematicsData data(model);
    const Eigen::VectorXd m = 0.5 * (model.motor_lower() + model.motor_upper());
    hand::SetMotorPositions(model, m, &data);
    hand::ComputeForwardKinematics(model, &data);
    hand::ComputeLinkPoses(model, &data);
    for (int l = 0; l < model.num_links(); ++l) {
      for (const hand::VisualMesh& vm : model.links()[l].meshes) {
        const fem::SurfaceMesh mesh = fem::LoadSurfaceMesh(vm.path, {.weld_tolerance = 1e-6});
        RigidShape shape;
        shape.kind = RigidShape::Kind::kMesh;
        for (const Vec3& v : mesh.vertices) shape.vertices.push_back(vm.X_LV * vm.scale.cwiseProduct(v));
        shape.triangles = mesh.triangles;
        s->rigid_triangles += static_cast<int>(shape.triangles.size());
        const Eigen::Isometry3d& X = data.X_WL[l];
        s->world.AddRigid(shape, Pose{X.linear(), X.translation()}, /*group=*/0);
      }
    }
    // The object: a cylinder through the fingertips, its axis the normal of their best plane.
    const Eigen::Matrix3Xd& tips = data.p_WT;
    s->centre = tips.rowwise().mean();
    const Eigen::Matrix3Xd d = tips.colwise() - s->centre;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(d * d.transpose());
    s->axis = eig.eigenvectors().col(0);
    double radius = 0;
    for (int i = 0; i < d.cols(); ++i)
      radius += (d.col(i) - d.col(i).dot(s->axis) * s->axis).norm() / d.cols();
    fem::CylinderMeshSpec spec{.radius = radius, .height = 2 * radius, .element_size = radius / 8};
    const fem::TetMesh cyl = fem::MakeCylinderMesh(spec);
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), s->axis);
    for (const Vec3& p : cyl.points)
      s->rest.push_back(s->centre + q * (p - Vec3(0, 0, radius)));
    const std::vector<Triangle> surface = fem::SurfaceTriangles(cyl);
    s->triangles = static_cast<int>(surface.size());
    Eigen::VectorXd x(3 * s->rest.size());
    for (std::size_t i = 0; i < s->rest.size(); ++i) x.segment<3>(3 * i) = s->rest[i];
    s->world.AddDeformable(surface, static_cast<int>(s->rest.size()), x, /*group=*/1);
    return s;
  }();
  return *scene;
}

void BM_HandAgainstDeformingObject(benchmark::State& state) {
  HandScene& s = Scene();
  Eigen::VectorXd x(3 * s.rest.size());
  std::vector<Contact> contacts;
  DetectionStats stats;
  int tick = 0;
  for (auto _ : state) {
    // The object breathes by up to 1 mm, so the tree is refitted every tick.
    const double amplitude = 0.001 * std::sin(0.3 * tick++);
    for (std::size_t i = 0; i < s.rest.size(); ++i) {
      const Vec3 r = s.rest[i] - s.centre;
      const Vec3 radial = r - r.dot(s.axis) * s.axis;
      x.segment<3>(3 * i) = s.rest[i] + amplitude * radial.normalized();
    }
    s.world.UpdateDeformable(0, x);
    stats = s.world.Detect({.margin = 0.001, .max_penetration = 1e-3 * state.range(0)}, contacts);
    benchmark::DoNotOptimize(contacts.data());
  }
  state.counters["object_triangles"] = s.triangles;
  state.counters["hand_triangles"] = s.rigid_triangles;
  state.counters["pairs"] = stats.candidate_pairs;
  state.counters["queries"] = stats.point_queries;
  state.counters["contacts"] = stats.contacts;
}
// Argument: the largest trusted penetration (mm), which bounds the point searches.
BENCHMARK(BM_HandAgainstDeformingObject)->Arg(2)->Arg(5)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pliant::contact

BENCHMARK_MAIN();

#include "body_collision.h"

#include "pliant/core/error.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::contact::internal {

void BodyCollision::Build(const std::vector<RigidCollisionModel*>& models) {
  models_ = models;
  world_ = std::make_unique<CollisionWorld>();
  deformable_ = -1;
  for (RigidCollisionModel* m : models) world_->AddRigid(m->shape(), m->PoseAt(0.0), m->group());
  ResetPoses(0.0);
}

void BodyCollision::Attach(const fem::VolumeMeshComponent& topology,
                           const core::SourceLocation& where, const std::string& who,
                           int num_nodes, const Eigen::VectorXd& x, int group) {
  const fem::TetMesh& mesh = topology.mesh();
  PLIANT_CHECK_INPUT(static_cast<int>(mesh.points.size()) == num_nodes, where, who,
                     ": topology has ", mesh.points.size(), " nodes, the solver's body ",
                     num_nodes, ": link the mesh the solver simulates");
  PLIANT_CHECK_INPUT(deformable_ < 0, where, who,
                     ": already linked by another solver; one response per body");
  num_nodes_ = num_nodes;
  const std::vector<Triangle> surface = fem::SurfaceTriangles(mesh);
  node_area_ = Eigen::VectorXd::Zero(num_nodes);
  for (const Triangle& t : surface) {
    const Vec3 e1 = mesh.points[t[1]] - mesh.points[t[0]], e2 = mesh.points[t[2]] - mesh.points[t[0]];
    const double area = 0.5 * e1.cross(e2).norm();
    for (int v : t) node_area_[v] += area / 3;
  }
  deformable_ = world_->AddDeformable(surface, num_nodes, x, group);
}

void BodyCollision::SetPoses(double time) {
  previous_ = current_;
  for (std::size_t i = 0; i < models_.size(); ++i) {
    current_[i] = models_[i]->PoseAt(time);
    world_->SetPose(static_cast<int>(i), current_[i]);
  }
}

void BodyCollision::ResetPoses(double time) {
  current_.resize(models_.size());
  SetPoses(time);
  previous_ = current_;
}

Vec3 BodyCollision::RigidDisplacement(const Contact& c) const {
  const Pose& now = current_[static_cast<std::size_t>(c.rigid)];
  const Pose& before = previous_[static_cast<std::size_t>(c.rigid)];
  const Vec3 p_L = now.rotation.transpose() * (c.point_rigid - now.translation);
  return c.point_rigid - before * p_L;
}

DetectionStats BodyCollision::Detect(const Eigen::VectorXd& x, const DetectionOptions& options,
                                     std::vector<Contact>& out) {
  PLIANT_ASSERT(deformable_ >= 0 && x.size() == 3 * num_nodes_);
  world_->UpdateDeformable(deformable_, x);
  return world_->Detect(options, out);
}

Vec3 BodyCollision::Report(const std::vector<Contact>& contacts, const std::vector<Vec3>& force,
                           const std::vector<bool>& pushing, double time,
                           std::vector<Vec3>& points, std::vector<Vec3>& forces) const {
  std::vector<Vec3> on_model(models_.size(), Vec3::Zero());
  std::vector<int> count(models_.size(), 0);
  points.clear();
  forces.clear();
  Vec3 total = Vec3::Zero();
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    if (!pushing[i]) continue;
    const Vec3& f = force[i];
    on_model[contacts[i].rigid] -= f;
    ++count[contacts[i].rigid];
    total += f;
    points.push_back(contacts[i].point_object);
    forces.push_back(f);
  }
  for (std::size_t m = 0; m < models_.size(); ++m) {
    models_[m]->force.set(on_model[m]);
    models_[m]->contacts.set(count[m]);
    models_[m]->origin.set({models_[m]->PoseAt(time).translation});
  }
  return total;
}

}  // namespace pliant::contact::internal

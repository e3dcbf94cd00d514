// What both contact responses share: the collision world of a body's surface and its rigid
// models, the poses at a time, and the reactions reported on the models.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "pliant/contact/collision.h"
#include "pliant/contact/components.h"
#include "pliant/fem/mesh_components.h"

namespace pliant::contact::internal {

class BodyCollision {
 public:
  /// A world with the models at time 0 (throws core::InputError for a bad shape).
  void Build(const std::vector<RigidCollisionModel*>& models);
  /// Adds the body's surface: `topology` must be the mesh of a body of num_nodes nodes at
  /// rest positions x. `who` names the response in errors.
  void Attach(const fem::VolumeMeshComponent& topology, const core::SourceLocation& where,
              const std::string& who, int num_nodes, const Eigen::VectorXd& x, int group);
  /// Poses the models at `time`, the end of a step; the poses they had (at its start) are kept
  /// for RigidDisplacement. ResetPoses sets both.
  void SetPoses(double time);
  void ResetPoses(double time);
  /// Motion over the step of the rigid material point at a contact: point_rigid at the current
  /// poses minus the same point of the shape at the previous ones (m).
  Vec3 RigidDisplacement(const Contact& contact) const;
  /// Detection at positions x (the tree refitted first).
  DetectionStats Detect(const Eigen::VectorXd& x, const DetectionOptions& options,
                        std::vector<Contact>& out);
  /// Sets each model's force (minus the forces on the body of its contacts), contacts and
  /// origin at `time`; returns the total force on the body and fills the points and forces of
  /// the contacts that push (`pushing`). `force`: the force on the object at each contact (N).
  Vec3 Report(const std::vector<Contact>& contacts, const std::vector<Vec3>& force,
              const std::vector<bool>& pushing, double time, std::vector<Vec3>& points,
              std::vector<Vec3>& forces) const;

  bool attached() const { return deformable_ >= 0; }
  int num_nodes() const { return num_nodes_; }
  /// Rest surface area around node i (m^2): a third of its boundary triangles.
  double node_area(int i) const { return node_area_[i]; }

 private:
  std::vector<RigidCollisionModel*> models_;
  std::unique_ptr<CollisionWorld> world_;
  std::vector<Pose> previous_, current_;
  Eigen::VectorXd node_area_;
  int deformable_ = -1;
  int num_nodes_ = 0;
};

}  // namespace pliant::contact::internal

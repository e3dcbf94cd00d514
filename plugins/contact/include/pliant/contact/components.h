// Contact components: rigid collision models (a CAD mesh through assimp, spheres, capsules,
// boxes) posed in the world or on a kinematic model's link, and the penalty response that
// pushes a FEM body out of them inside its solver's tangent (collision.h for the detection).
//
//   <RigidMeshModel name="finger" filename="meshes/distal.stl" scale="0.001"
//                   linkPositions="@../hand.linkPositions" linkRotations="@../hand.linkRotations"
//                   link="7"/>
//   <SphereModel name="indenter" radius="0.01" translation="0 0 0.0205" velocity="0 0 -0.001"/>
//   <PenaltyContactResponse name="contact" topology="@grid" models="@indenter @finger"
//                           areaStiffness="1e8"/>
//   <StaticSolver ... interactions="@contact"/>
//
// Penalty response [Hunek 1993; SOFA's PenaltyContactForceField]: a contact c whose signed
// distance d_c is below the skin `contactDistance` s pushes the object point along the contact
// normal n_c with lambda_c = k_c (s - d_c), spread on its nodes by the barycentric weights
// (w_a lambda_c n_c on node a); the rigid side takes -lambda_c n_c. The potential is
// k_c (s - d_c)^2 / 2, and the tangent K_ab = k_c w_a w_b n_c n_c^T (normal and weights held,
// the usual approximation: exact for a flat rigid face). With areaStiffness > 0, k_c is that
// times the object surface area around the contact point (a third of the boundary triangles
// at each node, at rest), so the pressure k_a (s - d) does not depend on the mesh.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "pliant/contact/collision.h"
#include "pliant/core/component.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/fem/mesh_components.h"

namespace pliant::contact {

namespace internal {
class BodyCollision;
}

/// A rigid shape and its pose X_WL = X_WK X_KL: X_KL from translation and rotation, X_WK the
/// pose of a link of a kinematic model (fields linked to e.g. SchunkHand.linkPositions and
/// .linkRotations) or the identity, the whole moving at `velocity` (a tool pressing at a rate).
class RigidCollisionModel : public core::Component {
 public:
  PLIANT_FIELD(Vec3, translation, Vec3::Zero(), "m", "p_KL: origin of the shape in its link frame");
  PLIANT_FIELD(Vec3, rotation, Vec3::Zero(), "rad", "R_KL as a rotation vector (axis times angle)");
  PLIANT_FIELD(Vec3, velocity, Vec3::Zero(), "m/s",
               "World velocity of the shape: p_WL(t) = p_WL(0) + velocity t");
  PLIANT_FIELD(std::vector<Vec3>, linkPositions, {}, "m",
               "Origins p_WK of a kinematic model's links (link it); empty: no link");
  PLIANT_FIELD(std::vector<double>, linkRotations, {}, "",
               "Rotations R_WK of the same links, 9 numbers per link, row-major (link it)");
  PLIANT_FIELD(int, link, 0, "", "Which link of linkPositions / linkRotations carries the shape",
               .min = 0.0);
  PLIANT_FIELD(int, group, -1, "",
               "Collision group: shapes and bodies of one group (>= 0) do not collide");
  PLIANT_FIELD(Vec3, force, Vec3::Zero(), "N",
               "Output: total contact force on the shape (the reaction of the object)",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, contacts, 0, "", "Output: contacts acting on the shape",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, origin, {}, "m",
               "Output: the shape's origin p_WL at the end of the last step (one point, to draw)",
               .kind = core::FieldKind::kOutput);

  void Init() override;
  /// X_WL at time t (s). Throws core::InputError if the link poses do not have `link`.
  Pose PoseAt(double time) const;
  /// The shape in frame L.
  virtual const RigidShape& shape() const = 0;
};

/// A triangle mesh from a file (STL, OBJ, PLY, DAE, ... through assimp). Collapsed triangles
/// are removed and edges not shared by exactly two triangles tolerated, with a warning that
/// counts them; the sign of a distance is then less certain near those edges.
class RigidMeshModel final : public RigidCollisionModel {
 public:
  PLIANT_FIELD(std::string, filename, "", "", "Mesh file, relative to the scene file",
               .required = true);
  PLIANT_FIELD(double, scale, 1.0, "", "Factor to metres (0.001 for a file in millimetres)",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, weldTolerance, 1e-9, "m",
               "Vertices closer than this (after scaling) are merged, joining STL facets");
  PLIANT_FIELD(int, removedTriangles, 0, "", "Output: collapsed triangles removed",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, openEdges, 0, "",
               "Output: edges not shared by exactly two triangles (tolerated)",
               .kind = core::FieldKind::kOutput);

  void Init() override;
  const RigidShape& shape() const override { return shape_; }

 private:
  RigidShape shape_;
};

class SphereModel final : public RigidCollisionModel {
 public:
  PLIANT_FIELD(double, radius, 0.01, "m", "Sphere radius", .min = 0.0, .min_open = true);
  void Init() override;
  const RigidShape& shape() const override { return shape_; }

 private:
  RigidShape shape_;
};

/// A capsule along its frame's z axis (a fingertip pad).
class CapsuleModel final : public RigidCollisionModel {
 public:
  PLIANT_FIELD(double, radius, 0.01, "m", "Capsule radius", .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, length, 0.02, "m", "Length of its axis segment (z from -length/2)",
               .min = 0.0);
  void Init() override;
  const RigidShape& shape() const override { return shape_; }

 private:
  RigidShape shape_;
};

class BoxModel final : public RigidCollisionModel {
 public:
  PLIANT_FIELD(Vec3, halfExtents, Vec3(0.01, 0.01, 0.01), "m", "Half sizes along x, y, z",
               .min = 0.0, .min_open = true);
  void Init() override;
  const RigidShape& shape() const override { return shape_; }

 private:
  RigidShape shape_;
};

/// The penalty response between the rigid models and the body of the solver that links it
/// (see the top of the file).
class PenaltyContactResponse final : public fem::BodyInteractionComponent {
 public:
  PLIANT_LINK(fem::VolumeMeshComponent, topology, "Mesh of the body (its boundary collides)",
              .required = true);
  PLIANT_LINK_LIST(RigidCollisionModel, models, "Rigid shapes that push the body",
                   .required = true);
  PLIANT_FIELD(double, stiffness, 1000.0, "N/m", "Penalty stiffness per contact point",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, areaStiffness, 0.0, "Pa/m",
               "If > 0: stiffness per unit of object surface area instead (pressure per metre "
               "of penetration)", .min = 0.0);
  PLIANT_FIELD(double, contactDistance, 0.0, "m",
               "Skin: surfaces repel once closer than this", .min = 0.0);
  PLIANT_FIELD(double, maxPenetration, 0.002, "m",
               "Deeper points are not contacts (the side of an open mesh is not trusted there)",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(int, group, -1, "", "Collision group of the body (see the models' group)");
  PLIANT_FIELD(double, damping, 0.0, "s",
               "Contact damping in implicit Euler: a dashpot c = damping * k per contact on the "
               "normal velocity of the object point relative to the shape's (0: none). The "
               "solvers' Rayleigh stiffness damping does not act on the penalty: it would damp "
               "the absolute velocity of nodes that a moving shape carries", .min = 0.0);
  PLIANT_FIELD(Vec3, contactForce, Vec3::Zero(), "N", "Output: total contact force on the body",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, contacts, 0, "", "Output: active contacts (pushing) at the end of the step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(double, penetration, 0.0, "m",
               "Output: deepest penetration past the skin at the end of the step",
               .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, contactPoints, {}, "m",
               "Output: object-side points of the active contacts", .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, contactForces, {}, "N",
               "Output: the force on the object at each of them", .kind = core::FieldKind::kOutput);
  PLIANT_FIELD(int, droppedContacts, 0, "",
               "Output: points deeper than maxPenetration at the end of the step (tunnelling: "
               "smaller steps or a stiffer penalty)", .kind = core::FieldKind::kOutput);

  PenaltyContactResponse();
  ~PenaltyContactResponse() override;
  void Init() override;
  void Attach(const fem::SoftBody& body) override;
  void Reset() override;
  void OnBeginStep(const core::StepContext& context) override;
  void OnEndStep(const core::StepContext& context) override;
  double AddForce(const Eigen::VectorXd& x, Eigen::VectorXd& f) override;
  void AddStiffness(double k_factor, fem::BlockSparseMatrix& a) const override;
  void AddDamping(const Eigen::VectorXd& v, Eigen::VectorXd& f, double c_factor,
                  fem::BlockSparseMatrix& a) const override;
  /// Detects again at the step's end state: the outputs are the contacts there.
  void AtEndOfStep(const Eigen::VectorXd& x) override;

  /// The active contacts of the last evaluation and their forces lambda (N).
  const std::vector<Contact>& active_contacts() const { return active_; }
  const std::vector<double>& forces() const { return lambda_; }

 private:
  std::unique_ptr<internal::BodyCollision> collision_;
  std::vector<Contact> found_, active_;
  std::vector<double> lambda_, k_;
  Eigen::VectorXd scratch_;
  double deepest_ = 0;
  int dropped_ = 0;
  double dt_ = 0;  // of the current step, for the shapes' velocities
  /// a += factor * (w_p w_q) n n^T over the active contacts, each scaled by scale[i].
  void AddNormalBlocks(double factor, const std::vector<double>& scale,
                       fem::BlockSparseMatrix& a) const;
};

}  // namespace pliant::contact

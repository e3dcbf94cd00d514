// Collision detection between rigid shapes (a hand's CAD meshes, fixtures, primitives) and the
// boundary surface of deforming FEM bodies, on FCL [Pan, Chitta & Manocha, "FCL: A general
// purpose library for collision and proximity queries", ICRA 2012] and libccd's GJK/EPA
// [Gilbert, Johnson & Keerthi 1988; van den Bergen 2001].
//
//   broad phase   fcl::DynamicAABBTreeCollisionManager over every model, boxes inflated by the
//                 contact margin; pairs of one group are skipped (a hand's links)
//   narrow phase  points against FCL's bounding-volume trees (AABB, built once for a rigid
//                 mesh in its frame, refitted every step for a deformable surface), a nearest
//                 triangle search bounded by the margin and the largest trusted penetration
//                 (FCL's collide has no margin); points against primitives in closed form
//   contacts      vertex-face pairs both ways: every deformable boundary vertex within the
//                 margin of (or inside) a rigid shape, and every rigid-mesh vertex within the
//                 margin of (or inside) the deformable surface; the object side as a triangle
//                 and barycentric weights, so a response spreads forces on the FEM nodes.
//                 Edge-edge pairs are not generated: a rigid edge crossing a deformable edge
//                 with neither vertex inside goes unseen, so meshes should be finer than the
//                 features that press.
//
// Signed distance: for a point and a triangle mesh, the distance to the closest point, negative
// inside, the side chosen by the angle-weighted pseudo-normal of the closest feature
// [Bærentzen & Aanæs, "Signed distance computation using the angle weighted pseudonormal",
// IEEE TVCG 2005]; meaningful for closed meshes and tolerated on open CAD meshes.
//
// Frames: a rigid shape is given in its own frame L and posed by X_WL (world = R p_L + t).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <vector>

namespace pliant::contact {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Triangle = std::array<int, 3>;  ///< vertex indices, counter-clockwise seen from outside

/// A rigid transform X_WL: p_W = rotation p_L + translation.
struct Pose {
  Mat3 rotation = Mat3::Identity();
  Vec3 translation = Vec3::Zero();
  Vec3 operator*(const Vec3& p_L) const { return rotation * p_L + translation; }
};

/// A rigid shape in its own frame L.
struct RigidShape {
  enum class Kind {
    kMesh,     ///< vertices + triangles (a CAD mesh; open or non-manifold meshes tolerated)
    kSphere,   ///< radius, centred at the origin
    kCapsule,  ///< radius, length: the segment from -length/2 to +length/2 along z, swept
    kBox,      ///< half_extents, centred
    kPlane,    ///< the half-space z <= 0 of L (outward normal +z)
  };
  Kind kind = Kind::kSphere;
  std::vector<Vec3> vertices;       ///< kMesh: #V (m)
  std::vector<Triangle> triangles;  ///< kMesh: #F
  double radius = 0;                ///< kSphere, kCapsule (m)
  double length = 0;                ///< kCapsule (m)
  Vec3 half_extents = Vec3::Zero(); ///< kBox (m)
};

/// One contact between a rigid shape and a deformable surface.
struct Contact {
  int rigid = -1;          ///< rigid model id (CollisionWorld::AddRigid)
  int deformable = -1;     ///< deformable model id (CollisionWorld::AddDeformable)
  int rigid_triangle = -1; ///< kMesh: the triangle of the closest point, else -1
  /// A rigid mesh's vertex: the index of the object's surface triangle it is closest to, else -1.
  int object_triangle = -1;
  /// The object-side point as barycentric weights of three nodes of the deformable body (node
  /// indices of the FEM state, not of the surface). A deformable vertex: {v, v, v}, {1, 0, 0}.
  std::array<int, 3> nodes{};
  Vec3 weights = Vec3::Zero();
  Vec3 point_object = Vec3::Zero();  ///< world (m)
  Vec3 point_rigid = Vec3::Zero();   ///< world (m)
  /// Unit world normal pointing from the rigid shape towards the object: the direction in
  /// which the object is pushed.
  Vec3 normal = Vec3::UnitZ();
  /// Signed distance (m): normal . (point_object - point_rigid); < 0 when they interpenetrate.
  double distance = 0;
};

struct DetectionOptions {
  /// Contacts are reported while the signed distance is below this (m, >= 0): the proximity
  /// that a response may act on before the surfaces touch.
  double margin = 0;
  /// Points deeper than this inside a shape (m, > 0) are not contacts: past it, the side of an
  /// open or non-manifold CAD mesh cannot be trusted, and a response would push the wrong way.
  double max_penetration = 0.002;
  /// Keep, of a rigid mesh's vertices against one object triangle, only the closest: the
  /// contact reduction of the responses (a fine CAD mesh on a coarser object).
  bool one_per_object_triangle = false;
};

struct DetectionStats {
  int candidate_pairs = 0;   ///< rigid-deformable model pairs from the broad phase
  int point_queries = 0;     ///< points tested against a shape or a tree in the narrow phase
  int contacts = 0;
  int too_deep = 0;          ///< points past max_penetration, dropped
};

/// Rigid and deformable models and the queries between them. Not thread-safe; no allocation
/// in Detect once the contact vector has grown to its working size.
class CollisionWorld {
 public:
  CollisionWorld();
  ~CollisionWorld();
  CollisionWorld(const CollisionWorld&) = delete;
  CollisionWorld& operator=(const CollisionWorld&) = delete;

  /// Adds a rigid shape posed by X_WL; models of the same `group` >= 0 never collide with each
  /// other (-1: no group). Returns its id (0, 1, ...). Throws core::InputError for a bad shape
  /// (no triangles, an index out of range, a non-finite coordinate, a non-positive size).
  int AddRigid(const RigidShape& shape, const Pose& X_WL, int group = -1);
  void SetPose(int rigid, const Pose& X_WL);
  const Pose& pose(int rigid) const;

  /// Adds the boundary surface of a deformable body of `num_nodes` nodes: triangles with
  /// outward normals (fem::ExtractBoundary) over node indices, at positions x (3 num_nodes,
  /// node-major). Returns its id (0, 1, ...).
  int AddDeformable(const std::vector<Triangle>& triangles, int num_nodes,
                    const Eigen::VectorXd& x, int group = -1);
  /// New positions: the FCL tree is refitted, not rebuilt.
  void UpdateDeformable(int deformable, const Eigen::VectorXd& x);

  /// Every contact with -max_penetration <= distance < margin between rigid and deformable
  /// models, overwriting `contacts`, in a deterministic order (rigid id, deformable id, the
  /// object's vertices then the rigid mesh's vertices, by index; with one_per_object_triangle
  /// the latter by object triangle). Deformable-deformable pairs
  /// are not tested.
  DetectionStats Detect(const DetectionOptions& options, std::vector<Contact>& contacts);

  int num_rigid() const;
  int num_deformable() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::contact

#include "pliant/contact/collision.h"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/halfspace.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/math/bv/AABB.h>
#include <fcl/narrowphase/collision_object.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <utility>

#include "pliant/core/error.h"
#include "pliant/fem/closest_point.h"

namespace pliant::contact {

namespace {

using Bvh = fcl::BVHModel<fcl::AABBd>;
constexpr double kInf = std::numeric_limits<double>::infinity();

// A triangle surface with the angle-weighted pseudo-normals of its faces, edges and vertices,
// for the sign of a point's distance [Bærentzen & Aanæs 2005].
struct PseudoNormals {
  std::vector<Vec3> face, vertex, edge;  // #F, #V, #E unit (or zero)
  std::vector<std::array<int, 3>> face_edges;  // edges ab, bc, ca of each face

  void BuildEdges(const std::vector<Triangle>& triangles) {
    std::map<std::pair<int, int>, int> ids;
    face_edges.resize(triangles.size());
    for (std::size_t f = 0; f < triangles.size(); ++f) {
      for (int e = 0; e < 3; ++e) {
        const int a = triangles[f][e], b = triangles[f][(e + 1) % 3];
        const auto key = std::minmax(a, b);
        auto [it, fresh] = ids.emplace(key, static_cast<int>(ids.size()));
        face_edges[f][e] = it->second;
      }
    }
    edge.assign(ids.size(), Vec3::Zero());
  }

  void Update(const std::vector<Triangle>& triangles, const std::vector<Vec3>& p, int num_vertices) {
    face.resize(triangles.size());
    vertex.assign(num_vertices, Vec3::Zero());
    std::fill(edge.begin(), edge.end(), Vec3::Zero());
    for (std::size_t f = 0; f < triangles.size(); ++f) {
      const Triangle& t = triangles[f];
      Vec3 n = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
      const double len = n.norm();
      n = len > 0 ? Vec3(n / len) : Vec3::Zero();
      face[f] = n;
      for (int k = 0; k < 3; ++k) {
        const Vec3 u = p[t[(k + 1) % 3]] - p[t[k]], w = p[t[(k + 2) % 3]] - p[t[k]];
        const double denom = u.norm() * w.norm();
        const double angle = denom > 0 ? std::acos(std::clamp(u.dot(w) / denom, -1.0, 1.0)) : 0;
        vertex[t[k]] += angle * n;
        edge[face_edges[f][k]] += n;
      }
    }
    for (Vec3& n : vertex)
      if (n.norm() > 0) n.normalize();
    for (Vec3& n : edge)
      if (n.norm() > 0) n.normalize();
  }

  const Vec3& At(std::size_t f, const Triangle& t, int feature) const {
    if (feature < 3) return vertex[t[feature]];
    if (feature < 6) return edge[face_edges[f][feature - 3]];
    return face[f];
  }
};

struct Nearest {
  int triangle = -1;
  fem::TrianglePoint where;
  double distance2 = kInf;
};

double BoxDistance2(const fcl::AABBd& box, const Vec3& p) {
  double d2 = 0;
  for (int a = 0; a < 3; ++a) {
    const double d = std::max({box.min_[a] - p[a], p[a] - box.max_[a], 0.0});
    d2 += d * d;
  }
  return d2;
}

// FCL's hierarchy (built or refitted by FCL) copied to flat arrays for the point searches: the
// node accessors are out-of-line calls into libfcl, which made them two thirds of a search.
struct FlatTree {
  std::vector<double> box;  // 6 per node: min x y z, max x y z
  std::vector<int> child;   // first child (the second is next to it), or -(triangle + 1)

  void CopyFrom(const Bvh& bvh) {
    const int n = bvh.getNumBVs();
    box.resize(6 * static_cast<std::size_t>(n));
    child.resize(n);
    for (int i = 0; i < n; ++i) {
      const fcl::BVNode<fcl::AABBd>& node = bvh.getBV(i);
      for (int a = 0; a < 3; ++a) {
        box[6 * i + a] = node.bv.min_[a];
        box[6 * i + 3 + a] = node.bv.max_[a];
      }
      child[i] = node.first_child;
    }
  }

  double Distance2(int i, const Vec3& p) const {
    const double* b = &box[6 * static_cast<std::size_t>(i)];
    double d2 = 0;
    for (int a = 0; a < 3; ++a) {
      const double d = std::max({b[a] - p[a], p[a] - b[3 + a], 0.0});
      d2 += d * d;
    }
    return d2;
  }
};

// The nearest triangle of the tree to q within `radius`, by a depth-first traversal pruned by
// the best distance so far, the nearer child first.
void FindNearest(const FlatTree& tree, const std::vector<Vec3>& p,
                 const std::vector<Triangle>& triangles, const Vec3& q, double radius,
                 std::vector<int>& stack, Nearest& best) {
  best = Nearest{};
  best.distance2 = radius * radius;
  stack.clear();
  stack.push_back(0);
  while (!stack.empty()) {
    const int id = stack.back();
    stack.pop_back();
    if (tree.Distance2(id, q) > best.distance2) continue;
    const int c = tree.child[id];
    if (c < 0) {
      const int f = -c - 1;
      const Triangle& t = triangles[f];
      const fem::TrianglePoint tp = fem::ClosestPointOnTriangle(q, p[t[0]], p[t[1]], p[t[2]]);
      const double d2 = (tp.point - q).squaredNorm();
      if (d2 <= best.distance2) {
        best.triangle = f;
        best.where = tp;
        best.distance2 = d2;
      }
      continue;
    }
    const double dl = tree.Distance2(c, q), dr = tree.Distance2(c + 1, q);
    if (dl < dr) {
      if (dr <= best.distance2) stack.push_back(c + 1);
      stack.push_back(c);
    } else {
      if (dl <= best.distance2) stack.push_back(c);
      stack.push_back(c + 1);
    }
  }
}

std::shared_ptr<Bvh> BuildTree(const std::vector<Vec3>& p, const std::vector<Triangle>& triangles) {
  auto bvh = std::make_shared<Bvh>();
  std::vector<fcl::Triangle> tris;
  tris.reserve(triangles.size());
  for (const Triangle& t : triangles) tris.emplace_back(t[0], t[1], t[2]);
  bvh->beginModel(static_cast<int>(tris.size()), static_cast<int>(p.size()));
  bvh->addSubModel(p, tris);
  bvh->endModel();
  return bvh;
}

void Inflate(fcl::CollisionGeometryd& geometry, double margin) {
  geometry.computeLocalAABB();
  geometry.aabb_local.min_.array() -= margin;
  geometry.aabb_local.max_.array() += margin;
  geometry.aabb_center = geometry.aabb_local.center();
  geometry.aabb_radius = (geometry.aabb_local.min_ - geometry.aabb_center).norm();
}

fcl::Transform3d ToFcl(const Pose& X) {
  fcl::Transform3d t = fcl::Transform3d::Identity();
  t.linear() = X.rotation;
  t.translation() = X.translation;
  return t;
}

bool Finite(const Vec3& v) { return v.allFinite(); }

// Signed distance of p (frame L) to a primitive, its nearest surface point and outward normal.
double PrimitiveDistance(const RigidShape& s, const Vec3& p, Vec3& closest, Vec3& normal) {
  switch (s.kind) {
    case RigidShape::Kind::kSphere: {
      const double r = p.norm();
      normal = r > 0 ? Vec3(p / r) : Vec3::UnitZ();
      closest = s.radius * normal;
      return r - s.radius;
    }
    case RigidShape::Kind::kCapsule: {
      const double h = 0.5 * s.length;
      const Vec3 axis(0, 0, std::clamp(p.z(), -h, h));
      const Vec3 d = p - axis;
      const double r = d.norm();
      normal = r > 0 ? Vec3(d / r) : Vec3::UnitX();
      closest = axis + s.radius * normal;
      return r - s.radius;
    }
    case RigidShape::Kind::kPlane:
      normal = Vec3::UnitZ();
      closest = Vec3(p.x(), p.y(), 0);
      return p.z();
    case RigidShape::Kind::kBox: {
      const Vec3& h = s.half_extents;
      const Vec3 q = p.cwiseAbs() - h;
      if ((q.array() > 0).any()) {  // outside: the clamped point
        closest = p.cwiseMax(-h).cwiseMin(h);
        const Vec3 d = p - closest;
        const double r = d.norm();
        normal = d / r;
        return r;
      }
      int axis = 0;  // inside: the nearest face
      q.maxCoeff(&axis);
      normal = Vec3::Zero();
      normal[axis] = p[axis] >= 0 ? 1 : -1;
      closest = p;
      closest[axis] = normal[axis] * h[axis];
      return q[axis];
    }
    case RigidShape::Kind::kMesh:
      break;
  }
  PLIANT_ASSERT(false, "PrimitiveDistance on a mesh");
  return 0;
}

}  // namespace

struct CollisionWorld::Impl {
  struct Rigid {
    RigidShape shape;
    Pose pose;
    int group = -1;
    std::shared_ptr<Bvh> bvh;  // kMesh, frame L
    FlatTree tree;
    PseudoNormals normals;     // kMesh, frame L
    std::shared_ptr<fcl::CollisionGeometryd> geometry;
    std::unique_ptr<fcl::CollisionObjectd> object;
  };
  struct Deformable {
    std::vector<Triangle> triangles;
    std::vector<int> vertices;  // boundary nodes, sorted
    int num_nodes = 0;
    int group = -1;
    std::vector<Vec3> x;        // all nodes, world
    std::shared_ptr<Bvh> bvh;   // world
    FlatTree tree;
    PseudoNormals normals;
    std::unique_ptr<fcl::CollisionObjectd> object;
  };
  std::vector<Rigid> rigid;
  std::vector<Deformable> deformable;
  fcl::DynamicAABBTreeCollisionManagerd manager;
  bool manager_ready = false;
  double inflated = -1;  // the margin the boxes are inflated by
  std::vector<int> stack;
  std::vector<std::pair<int, int>> pairs;  // (rigid, deformable)

  // Object ids in the broad phase: rigid i -> 2 i, deformable j -> 2 j + 1.
  static void* Tag(int id, bool is_deformable) {
    return reinterpret_cast<void*>(static_cast<std::intptr_t>(2 * id + (is_deformable ? 1 : 0)));
  }

  void Reinflate(double margin) {
    // Half the margin on each side: two boxes overlap iff their models may be that close.
    for (Rigid& r : rigid) {
      if (r.shape.kind == RigidShape::Kind::kPlane) continue;
      Inflate(*r.geometry, 0.5 * margin);
      r.object->computeAABB();
    }
    for (Deformable& d : deformable) {
      Inflate(*d.bvh, 0.5 * margin);
      d.object->computeAABB();
    }
    inflated = margin;
  }

  void Register(fcl::CollisionObjectd* object) {
    manager.registerObject(object);
    manager_ready = false;
  }

  static bool Collect(fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* data) {
    auto* self = static_cast<Impl*>(data);
    const auto a = reinterpret_cast<std::intptr_t>(o1->getUserData());
    const auto b = reinterpret_cast<std::intptr_t>(o2->getUserData());
    if ((a & 1) == (b & 1)) return false;  // rigid-rigid, deformable-deformable
    const int r = static_cast<int>((a & 1) ? b / 2 : a / 2);
    const int d = static_cast<int>((a & 1) ? a / 2 : b / 2);
    const int gr = self->rigid[r].group, gd = self->deformable[d].group;
    if (gr >= 0 && gr == gd) return false;
    self->pairs.emplace_back(r, d);
    return false;
  }

  void Pair(int r, int d, const DetectionOptions& options, std::vector<Contact>& out,
            DetectionStats& stats);
};

CollisionWorld::CollisionWorld() : impl_(std::make_unique<Impl>()) {}
CollisionWorld::~CollisionWorld() = default;

int CollisionWorld::num_rigid() const { return static_cast<int>(impl_->rigid.size()); }
int CollisionWorld::num_deformable() const { return static_cast<int>(impl_->deformable.size()); }

int CollisionWorld::AddRigid(const RigidShape& shape, const Pose& X_WL, int group) {
  const core::SourceLocation here{};
  Impl::Rigid r;
  r.shape = shape;
  r.pose = X_WL;
  r.group = group;
  PLIANT_CHECK_INPUT(X_WL.rotation.allFinite() && Finite(X_WL.translation), here,
                     "rigid shape: non-finite pose");
  using K = RigidShape::Kind;
  switch (shape.kind) {
    case K::kMesh: {
      PLIANT_CHECK_INPUT(!shape.triangles.empty(), here, "rigid mesh: no triangles");
      const int nv = static_cast<int>(shape.vertices.size());
      for (std::size_t i = 0; i < shape.vertices.size(); ++i)
        PLIANT_CHECK_INPUT(Finite(shape.vertices[i]), here, "rigid mesh: vertex ", i,
                           " has a non-finite coordinate");
      for (std::size_t f = 0; f < shape.triangles.size(); ++f)
        for (int v : shape.triangles[f])
          PLIANT_CHECK_INPUT(v >= 0 && v < nv, here, "rigid mesh: triangle ", f, " uses vertex ",
                             v, ", out of range [0, ", nv, ")");
      r.bvh = BuildTree(shape.vertices, shape.triangles);
      r.tree.CopyFrom(*r.bvh);
      r.normals.BuildEdges(shape.triangles);
      r.normals.Update(shape.triangles, shape.vertices, nv);
      r.geometry = r.bvh;
      break;
    }
    case K::kSphere:
      PLIANT_CHECK_INPUT(shape.radius > 0, here, "sphere: radius = ", shape.radius,
                         " must be positive");
      r.geometry = std::make_shared<fcl::Sphered>(shape.radius);
      break;
    case K::kCapsule:
      PLIANT_CHECK_INPUT(shape.radius > 0 && shape.length >= 0, here, "capsule: radius = ",
                         shape.radius, " must be positive and length = ", shape.length,
                         " non-negative");
      r.geometry = std::make_shared<fcl::Capsuled>(shape.radius, shape.length);
      break;
    case K::kBox:
      PLIANT_CHECK_INPUT((shape.half_extents.array() > 0).all(), here,
                         "box: every half extent must be positive");
      r.geometry = std::make_shared<fcl::Boxd>(2.0 * shape.half_extents);
      break;
    case K::kPlane:
      r.geometry = std::make_shared<fcl::Halfspaced>(Vec3::UnitZ(), 0.0);
      break;
  }
  r.object = std::make_unique<fcl::CollisionObjectd>(r.geometry, ToFcl(X_WL));
  const int id = num_rigid();
  r.object->setUserData(Impl::Tag(id, false));
  impl_->rigid.push_back(std::move(r));
  // A half-space's box is infinite: it pairs with every deformable model outside the tree.
  if (shape.kind != K::kPlane) impl_->Register(impl_->rigid.back().object.get());
  impl_->inflated = -1;
  return id;
}

void CollisionWorld::SetPose(int rigid, const Pose& X_WL) {
  PLIANT_ASSERT(rigid >= 0 && rigid < num_rigid());
  Impl::Rigid& r = impl_->rigid[rigid];
  r.pose = X_WL;
  r.object->setTransform(ToFcl(X_WL));
  r.object->computeAABB();
}

const Pose& CollisionWorld::pose(int rigid) const {
  PLIANT_ASSERT(rigid >= 0 && rigid < num_rigid());
  return impl_->rigid[rigid].pose;
}

int CollisionWorld::AddDeformable(const std::vector<Triangle>& triangles, int num_nodes,
                                  const Eigen::VectorXd& x, int group) {
  const core::SourceLocation here{};
  PLIANT_CHECK_INPUT(!triangles.empty(), here, "deformable surface: no triangles");
  PLIANT_CHECK_INPUT(x.size() == 3 * num_nodes, here, "deformable surface: ", x.size(),
                     " coordinates, expected ", 3 * num_nodes);
  Impl::Deformable d;
  d.triangles = triangles;
  d.num_nodes = num_nodes;
  d.group = group;
  for (std::size_t f = 0; f < triangles.size(); ++f)
    for (int v : triangles[f]) {
      PLIANT_CHECK_INPUT(v >= 0 && v < num_nodes, here, "deformable surface: triangle ", f,
                         " uses node ", v, ", out of range [0, ", num_nodes, ")");
      d.vertices.push_back(v);
    }
  std::sort(d.vertices.begin(), d.vertices.end());
  d.vertices.erase(std::unique(d.vertices.begin(), d.vertices.end()), d.vertices.end());
  d.x.resize(num_nodes);
  for (int i = 0; i < num_nodes; ++i) d.x[i] = x.segment<3>(3 * i);
  d.bvh = BuildTree(d.x, triangles);
  d.tree.CopyFrom(*d.bvh);
  d.normals.BuildEdges(triangles);
  d.normals.Update(triangles, d.x, num_nodes);
  d.object = std::make_unique<fcl::CollisionObjectd>(d.bvh, fcl::Transform3d::Identity());
  const int id = num_deformable();
  d.object->setUserData(Impl::Tag(id, true));
  impl_->deformable.push_back(std::move(d));
  impl_->Register(impl_->deformable.back().object.get());
  impl_->inflated = -1;
  return id;
}

void CollisionWorld::UpdateDeformable(int deformable, const Eigen::VectorXd& x) {
  PLIANT_ASSERT(deformable >= 0 && deformable < num_deformable());
  Impl::Deformable& d = impl_->deformable[deformable];
  PLIANT_ASSERT(x.size() == 3 * d.num_nodes);
  for (int i = 0; i < d.num_nodes; ++i) d.x[i] = x.segment<3>(3 * i);
  d.bvh->beginUpdateModel();
  d.bvh->updateSubModel(d.x);
  d.bvh->endUpdateModel(/*refit=*/true, /*bottomup=*/true);
  d.tree.CopyFrom(*d.bvh);
  d.normals.Update(d.triangles, d.x, d.num_nodes);
  if (impl_->inflated >= 0) Inflate(*d.bvh, 0.5 * impl_->inflated);
  d.object->computeAABB();
}

void CollisionWorld::Impl::Pair(int ri, int di, const DetectionOptions& options,
                                std::vector<Contact>& out, DetectionStats& stats) {
  const Rigid& r = rigid[ri];
  const Deformable& d = deformable[di];
  const double reach = std::max(options.margin, options.max_penetration);
  const Mat3 R_LW = r.pose.rotation.transpose();
  const bool is_mesh = r.shape.kind == RigidShape::Kind::kMesh;
  fcl::AABBd local_box;  // the rigid shape's box in L, grown by the reach
  if (r.shape.kind != RigidShape::Kind::kPlane) {
    local_box = r.geometry->aabb_local;
    const double grow = reach - 0.5 * std::max(inflated, 0.0);
    local_box.min_.array() -= grow;
    local_box.max_.array() += grow;
  }
  auto emit = [&](Contact c) {
    if (c.distance >= options.margin) return;
    if (c.distance < -options.max_penetration) {
      ++stats.too_deep;
      return;
    }
    c.rigid = ri;
    c.deformable = di;
    out.push_back(c);
  };
  // Deformable vertices against the rigid shape.
  Nearest hit;
  for (int v : d.vertices) {
    const Vec3& p_W = d.x[v];
    const Vec3 p_L = R_LW * (p_W - r.pose.translation);
    if (r.shape.kind != RigidShape::Kind::kPlane && BoxDistance2(local_box, p_L) > 0) continue;
    ++stats.point_queries;
    Contact c;
    c.nodes = {v, v, v};
    c.weights = Vec3(1, 0, 0);
    c.point_object = p_W;
    if (is_mesh) {
      FindNearest(r.tree, r.shape.vertices, r.shape.triangles, p_L, reach, stack, hit);
      if (hit.triangle < 0) continue;
      const Triangle& t = r.shape.triangles[hit.triangle];
      const Vec3 offset = p_L - hit.where.point;
      const Vec3& pseudo = r.normals.At(hit.triangle, t, hit.where.feature);
      const double sign = offset.dot(pseudo) >= 0 ? 1.0 : -1.0;
      const double len = std::sqrt(hit.distance2);
      const Vec3 n_L = len > 1e-12 ? Vec3(sign * offset / len) : pseudo;
      c.rigid_triangle = hit.triangle;
      c.point_rigid = r.pose * hit.where.point;
      c.normal = r.pose.rotation * n_L;
      c.distance = sign * len;
    } else {
      Vec3 closest, n_L;
      c.distance = PrimitiveDistance(r.shape, p_L, closest, n_L);
      c.point_rigid = r.pose * closest;
      c.normal = r.pose.rotation * n_L;
    }
    emit(c);
  }
  if (!is_mesh) return;
  // Rigid mesh vertices against the deformable surface.
  const std::size_t first_rigid_vertex = out.size();
  fcl::AABBd box = d.bvh->getBV(0).bv;
  box.min_.array() -= reach;
  box.max_.array() += reach;
  for (std::size_t i = 0; i < r.shape.vertices.size(); ++i) {
    const Vec3 q_W = r.pose * r.shape.vertices[i];
    if (BoxDistance2(box, q_W) > 0) continue;
    ++stats.point_queries;
    FindNearest(d.tree, d.x, d.triangles, q_W, reach, stack, hit);
    if (hit.triangle < 0) continue;
    const Triangle& t = d.triangles[hit.triangle];
    const Vec3 offset = q_W - hit.where.point;  // object surface to the rigid vertex
    const Vec3& pseudo = d.normals.At(hit.triangle, t, hit.where.feature);
    const double sign = offset.dot(pseudo) >= 0 ? 1.0 : -1.0;  // > 0: vertex outside the object
    const double len = std::sqrt(hit.distance2);
    Contact c;
    c.rigid_triangle = -1;
    c.nodes = {t[0], t[1], t[2]};
    c.weights = hit.where.barycentric;
    c.point_object = hit.where.point;
    c.point_rigid = q_W;
    c.normal = len > 1e-12 ? Vec3(-sign * offset / len) : Vec3(-pseudo);
    c.distance = sign * len;
    c.object_triangle = hit.triangle;
    emit(c);
  }
  if (!options.one_per_object_triangle) return;
  // The closest (deepest) rigid vertex of each object triangle: a CAD mesh finer than the
  // object puts many vertices on one triangle, rows that are nearly parallel (W near singular)
  // and, for a penalty scaled by the object's area, counted once each.
  // Sorted by triangle then distance, stable: the first of each triangle is kept, in the order
  // of the triangles (deterministic).
  std::stable_sort(out.begin() + std::ptrdiff_t(first_rigid_vertex), out.end(),
                   [](const Contact& a, const Contact& b) {
                     return a.object_triangle != b.object_triangle
                                ? a.object_triangle < b.object_triangle
                                : a.distance < b.distance;
                   });
  std::size_t kept = first_rigid_vertex;
  for (std::size_t i = first_rigid_vertex; i < out.size(); ++i)
    if (i == first_rigid_vertex || out[i].object_triangle != out[kept - 1].object_triangle)
      out[kept++] = out[i];
  out.resize(kept);
}

DetectionStats CollisionWorld::Detect(const DetectionOptions& options,
                                      std::vector<Contact>& contacts) {
  PLIANT_ASSERT(options.margin >= 0 && options.max_penetration > 0);
  Impl& m = *impl_;
  contacts.clear();
  DetectionStats stats;
  if (m.inflated != options.margin) m.Reinflate(options.margin);
  if (!m.manager_ready) {
    m.manager.setup();
    m.manager_ready = true;
  }
  m.manager.update();  // the boxes of the moved and refitted models (and of the first call)
  m.pairs.clear();
  m.manager.collide(&m, &Impl::Collect);
  for (int r = 0; r < num_rigid(); ++r) {
    if (m.rigid[r].shape.kind != RigidShape::Kind::kPlane) continue;
    for (int d = 0; d < num_deformable(); ++d) {
      const int g = m.rigid[r].group;
      if (g < 0 || g != m.deformable[d].group) m.pairs.emplace_back(r, d);
    }
  }
  std::sort(m.pairs.begin(), m.pairs.end());
  m.pairs.erase(std::unique(m.pairs.begin(), m.pairs.end()), m.pairs.end());
  stats.candidate_pairs = static_cast<int>(m.pairs.size());
  for (const auto& [r, d] : m.pairs) m.Pair(r, d, options, contacts, stats);
  stats.contacts = static_cast<int>(contacts.size());
  return stats;
}

}  // namespace pliant::contact

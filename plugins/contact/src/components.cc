#include "pliant/contact/components.h"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <map>

#include "body_collision.h"
#include "pliant/core/error.h"
#include "pliant/core/registry.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::contact {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------- rigid models

void RigidCollisionModel::Init() {
  origin.set({PoseAt(0.0).translation});  // checks the link now, not at the first step
}

Pose RigidCollisionModel::PoseAt(double time) const {
  Pose X_KL;
  const double angle = rotation().norm();
  if (angle > 0) X_KL.rotation = Eigen::AngleAxisd(angle, rotation() / angle).toRotationMatrix();
  X_KL.translation = translation();
  Pose X_WL = X_KL;
  if (!linkPositions().empty()) {
    const std::size_t k = std::size_t(link());
    PLIANT_CHECK_INPUT(
        k < linkPositions().size() && linkRotations().size() == 9 * linkPositions().size(),
        link.is_set() ? link.location() : location(), Describe(), ": link ", k,
        " needs linkPositions with more than ", k, " points (got ", linkPositions().size(),
        ") and 9 rotation numbers per link (got ", linkRotations().size(), ")");
    Mat3 R_WK;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R_WK(r, c) = linkRotations()[9 * k + 3 * r + c];
    X_WL.rotation = R_WK * X_KL.rotation;
    X_WL.translation = R_WK * X_KL.translation + linkPositions()[k];
  }
  X_WL.translation += time * velocity();
  return X_WL;
}

void RigidMeshModel::Init() {
  RigidCollisionModel::Init();
  fs::path path(filename());
  if (path.is_relative() && !filename.location().file.empty())
    path = fs::path(filename.location().file).parent_path() / path;
  fem::SurfaceMesh mesh;
  try {
    mesh = fem::LoadSurfaceMesh(path, {.weld_tolerance = weldTolerance() / scale()});
  } catch (const core::InputError& e) {
    throw core::InputError(filename.location(),
                           core::StrCat(Describe(), ": ", path.string(), ": ", e.message()));
  }
  shape_ = RigidShape{};
  shape_.kind = RigidShape::Kind::kMesh;
  shape_.vertices.reserve(mesh.vertices.size());
  for (const Vec3& v : mesh.vertices) shape_.vertices.push_back(scale() * v);
  shape_.triangles = mesh.triangles;
  std::map<std::pair<int, int>, int> uses;
  for (const Triangle& t : mesh.triangles)
    for (int e = 0; e < 3; ++e) ++uses[std::minmax(t[e], t[(e + 1) % 3])];
  const int open = static_cast<int>(
      std::count_if(uses.begin(), uses.end(), [](const auto& u) { return u.second != 2; }));
  removedTriangles.set(mesh.removed_triangles);
  openEdges.set(open);
  if (mesh.removed_triangles > 0 || open > 0) {
    std::cerr << core::FormatDiagnostic(
                     filename.location(),
                     core::StrCat(Describe(), ": ", path.string(), ": removed ", mesh.removed_triangles,
                            " collapsed triangles; ", open,
                            " edges not shared by exactly two triangles, tolerated (the side of "
                            "a point near them is less certain)"),
                     "warning")
              << "\n";
  }
}

void SphereModel::Init() {
  RigidCollisionModel::Init();
  shape_ = RigidShape{.kind = RigidShape::Kind::kSphere, .radius = radius()};
}

void CapsuleModel::Init() {
  RigidCollisionModel::Init();
  shape_ = RigidShape{.kind = RigidShape::Kind::kCapsule, .radius = radius(), .length = length()};
}

void BoxModel::Init() {
  RigidCollisionModel::Init();
  shape_ = RigidShape{.kind = RigidShape::Kind::kBox, .half_extents = halfExtents()};
}

// ---------------------------------------------------------------------------- penalty

PenaltyContactResponse::PenaltyContactResponse()
    : collision_(std::make_unique<internal::BodyCollision>()) {}
PenaltyContactResponse::~PenaltyContactResponse() = default;

void PenaltyContactResponse::Init() { collision_->Build(models.get()); }

void PenaltyContactResponse::Attach(const fem::SoftBody& body) {
  collision_->Attach(*topology.get(), topology.location(), Describe(), body.num_nodes(),
                     body.RestState().x, group());
}

void PenaltyContactResponse::Reset() {
  active_.clear();
  lambda_.clear();
  collision_->ResetPoses(0.0);
}

void PenaltyContactResponse::OnBeginStep(const core::StepContext& context) {
  // The solvers find the state at the end of the step: the shapes where they will be then.
  collision_->SetPoses(context.time + context.dt);
  dt_ = context.dt;
}

double PenaltyContactResponse::AddForce(const Eigen::VectorXd& x, Eigen::VectorXd& f) {
  const double skin = contactDistance();
  const DetectionStats stats = collision_->Detect(
      x, {.margin = skin,
          .max_penetration = maxPenetration() + skin,
          .one_per_object_triangle = true}, found_);
  dropped_ = stats.too_deep;
  active_.clear();
  lambda_.clear();
  k_.clear();
  double energy = 0;
  deepest_ = 0;
  for (const Contact& c : found_) {
    const double depth = skin - c.distance;
    if (depth <= 0) continue;
    double k = stiffness();
    if (areaStiffness() > 0) {
      double area = 0;
      for (int a = 0; a < 3; ++a) area += c.weights[a] * collision_->node_area(c.nodes[a]);
      k = areaStiffness() * area;
    }
    const double lambda = k * depth;
    for (int a = 0; a < 3; ++a)
      if (c.weights[a] != 0) f.segment<3>(3 * c.nodes[a]) += (c.weights[a] * lambda) * c.normal;
    energy += 0.5 * k * depth * depth;
    deepest_ = std::max(deepest_, depth);
    active_.push_back(c);
    lambda_.push_back(lambda);
    k_.push_back(k);
  }
  return energy;
}

void PenaltyContactResponse::AddNormalBlocks(double factor, const std::vector<double>& scale,
                                             fem::BlockSparseMatrix& a) const {
  for (std::size_t i = 0; i < active_.size(); ++i) {
    const Contact& c = active_[i];
    const Mat3 nn = (factor * scale[i]) * c.normal * c.normal.transpose();
    for (int p = 0; p < 3; ++p) {
      if (c.weights[p] == 0) continue;
      for (int q = 0; q < 3; ++q) {
        if (c.weights[q] == 0) continue;
        const int i_node = c.nodes[p], j_node = c.nodes[q];
        if (i_node > j_node) continue;  // upper block triangle; (j, i) is the transpose
        const int slot = a.BlockIndex(i_node, j_node);
        PLIANT_ASSERT(slot >= 0, "contact nodes outside one element");
        double* b = a.block(slot);
        const double w = c.weights[p] * c.weights[q];
        for (int r = 0; r < 3; ++r)
          for (int s = 0; s < 3; ++s) b[3 * r + s] += w * nn(r, s);
      }
    }
  }
}

void PenaltyContactResponse::AddStiffness(double k_factor, fem::BlockSparseMatrix& a) const {
  AddNormalBlocks(k_factor, k_, a);
}

void PenaltyContactResponse::AddDamping(const Eigen::VectorXd& v, Eigen::VectorXd& f,
                                        double c_factor, fem::BlockSparseMatrix& a) const {
  if (!(damping() > 0) || active_.empty()) return;
  // Each contact a dashpot c = damping k on the normal velocity of the object point relative
  // to the shape's material point (its motion over the step / dt).
  std::vector<double> c(active_.size());
  for (std::size_t i = 0; i < active_.size(); ++i) {
    const Contact& k = active_[i];
    c[i] = damping() * k_[i];
    Vec3 vp = Vec3::Zero();
    for (int p = 0; p < 3; ++p) vp += k.weights[p] * v.segment<3>(3 * k.nodes[p]);
    const Vec3 vr = dt_ > 0 ? Vec3(collision_->RigidDisplacement(k) / dt_) : Vec3::Zero();
    const double vn = k.normal.dot(vp - vr);
    for (int p = 0; p < 3; ++p)
      if (k.weights[p] != 0) f.segment<3>(3 * k.nodes[p]) -= (k.weights[p] * c[i] * vn) * k.normal;
  }
  AddNormalBlocks(c_factor, c, a);
}

void PenaltyContactResponse::AtEndOfStep(const Eigen::VectorXd& x) {
  scratch_.setZero(x.size());
  AddForce(x, scratch_);
}

void PenaltyContactResponse::OnEndStep(const core::StepContext& context) {
  std::vector<Vec3> points, forces, force(active_.size());
  for (std::size_t i = 0; i < active_.size(); ++i) force[i] = lambda_[i] * active_[i].normal;
  contactForce.set(collision_->Report(active_, force, std::vector<bool>(active_.size(), true),
                                      context.time + context.dt, points, forces));
  contactPoints.set(std::move(points));
  contactForces.set(std::move(forces));
  contacts.set(static_cast<int>(active_.size()));
  penetration.set(deepest_);
  droppedContacts.set(dropped_);
}

PLIANT_REGISTER_COMPONENT(RigidMeshModel, "Contact",
                          "Rigid triangle mesh (STL, OBJ, DAE, ... through assimp) for collision");
PLIANT_REGISTER_COMPONENT(SphereModel, "Contact", "Rigid sphere for collision");
PLIANT_REGISTER_COMPONENT(CapsuleModel, "Contact", "Rigid capsule (a fingertip pad) for collision");
PLIANT_REGISTER_COMPONENT(BoxModel, "Contact", "Rigid box for collision");
PLIANT_REGISTER_COMPONENT(PenaltyContactResponse, "Contact",
                          "Penalty contact between rigid models and a FEM body, in its solver's "
                          "tangent");

}  // namespace pliant::contact

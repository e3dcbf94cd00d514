#include "pliant/fem/soft_body.h"

#include <algorithm>

#include "pliant/core/error.h"
#include "pliant/fem/mass.h"

namespace pliant::fem {

namespace {

// The corner tetrahedra's model: the rest positions and validation for every law.
TetFemParameters Corotated(TetFemParameters p) {
  p.law = MaterialLaw::kCorotated;
  return p;
}

}  // namespace

SoftBody::SoftBody(const TetMesh& mesh, const TetFemParameters& fem,
                   const Eigen::VectorXd& node_mass)
    : fem_(mesh, Corotated(fem)), data_(fem_.MakeData()) {
  PLIANT_CHECK_INPUT(node_mass.size() == fem_.num_nodes(), core::SourceLocation{},
                     "mass: ", node_mass.size(), " node masses, expected ", fem_.num_nodes());
  PLIANT_CHECK_INPUT((node_mass.array() > 0).all(), core::SourceLocation{},
                     "mass: every node mass must be positive (a node outside all tetrahedra?)");
  mass_ = ExpandToDofs(node_mass);
  if (fem.law != MaterialLaw::kCorotated) {
    hyperelastic_.emplace(mesh, fem);
    hyperelastic_data_ = hyperelastic_->MakeData();
    pattern_ = hyperelastic_->MakePattern();
    hyperelastic_slots_ = hyperelastic_->ElementSlots(pattern_);
  } else if (mesh.quadratic()) {
    quadratic_.emplace(mesh, fem);
    quadratic_data_ = quadratic_->MakeData();
    pattern_ = quadratic_->MakePattern();
    quadratic_slots_ = quadratic_->ElementSlots(pattern_);
  } else {
    pattern_ = BlockSparseMatrix::FromTetrahedra(fem_.num_nodes(), mesh.tetrahedra);
    slots_ = fem_.ElementSlots(pattern_);
  }
  contact_nodes_.reserve(fem_.num_nodes());
}

void SoftBody::SetFixedNodes(const std::vector<int>& nodes) {
  for (int i : nodes)
    PLIANT_CHECK_INPUT(i >= 0 && i < num_nodes(), core::SourceLocation{}, "FixedConstraint: index ",
                       i, " out of range [0, ", num_nodes(), ")");
  fixed_.clear();
  for (int i : nodes)
    for (int a = 0; a < 3; ++a) fixed_.push_back(3 * i + a);
  std::sort(fixed_.begin(), fixed_.end());
  fixed_.erase(std::unique(fixed_.begin(), fixed_.end()), fixed_.end());
}

void SoftBody::AddFixedDofs(const std::vector<int>& dofs) {
  for (int d : dofs)
    PLIANT_CHECK_INPUT(d >= 0 && d < num_dofs(), core::SourceLocation{},
                       "PartialFixedConstraint: dof ", d, " out of range [0, ", num_dofs(), ")");
  fixed_.insert(fixed_.end(), dofs.begin(), dofs.end());
  std::sort(fixed_.begin(), fixed_.end());
  fixed_.erase(std::unique(fixed_.begin(), fixed_.end()), fixed_.end());
}

void SoftBody::SetPointForces(std::vector<PointForce> forces) {
  for (const PointForce& p : forces)
    PLIANT_CHECK_INPUT(p.node >= 0 && p.node < num_nodes(), core::SourceLocation{},
                       "ConstantForceField: index ", p.node, " out of range [0, ", num_nodes(),
                       ")");
  point_forces_ = std::move(forces);
}

void SoftBody::SetGravity(const Vec3& gravity, bool enabled) {
  gravity_ = gravity;
  gravity_enabled_ = enabled;
}

void SoftBody::SetPlane(std::optional<PenaltyPlane> plane) {
  if (plane) {
    PLIANT_CHECK_INPUT(plane->normal.norm() > 0 && plane->stiffness > 0, core::SourceLocation{},
                       "PlaneContact: normal must be non-zero and stiffness = ", plane->stiffness,
                       " positive");
    plane->normal.normalize();
  }
  plane_ = plane;
}

Eigen::VectorXd SoftBody::ExternalLoad() const {
  Eigen::VectorXd f = Eigen::VectorXd::Zero(num_dofs());
  if (gravity_enabled_)
    for (int i = 0; i < num_nodes(); ++i) f.segment<3>(3 * i) = mass_[3 * i] * gravity_;
  for (const PointForce& p : point_forces_) f.segment<3>(3 * p.node) += p.force;
  return f;
}

SoftBodyState SoftBody::RestState() const {
  return {fem_.rest_positions(), Eigen::VectorXd::Zero(num_dofs()), 0.0};
}

void SoftBody::ComputeForce(const Eigen::VectorXd& x, Eigen::VectorXd& f) {
  PLIANT_ASSERT(x.size() == num_dofs() && f.size() == num_dofs());
  f.setZero();
  if (hyperelastic_) {
    hyperelastic_->AddForce(x, hyperelastic_data_, f);
    data_.num_inverted = hyperelastic_data_.num_inverted;
    data_.energy = hyperelastic_data_.energy;
  } else if (quadratic_) {
    quadratic_->AddForce(x, quadratic_data_, f);
    data_.num_inverted = quadratic_data_.num_inverted;
    data_.energy = quadratic_data_.energy;
  } else {
    fem_.AddForce(x, data_, f);
  }
  AddNodalForces(x, f);
}

void SoftBody::ComputeForceAndStiffness(const Eigen::VectorXd& x, Eigen::VectorXd& f,
                                        double k_factor, BlockSparseMatrix& a,
                                        double interaction_k_factor) {
  PLIANT_ASSERT(x.size() == num_dofs() && f.size() == num_dofs());
  PLIANT_ASSERT(a.num_blocks() == pattern_.num_blocks());
  f.setZero();
  a.SetZero();
  if (hyperelastic_) {
    hyperelastic_->AddForceAndStiffness(x, hyperelastic_data_, f, k_factor, hyperelastic_slots_,
                                        a);
    data_.num_inverted = hyperelastic_data_.num_inverted;
    data_.energy = hyperelastic_data_.energy;
  } else if (quadratic_) {
    quadratic_->AddForceAndStiffness(x, quadratic_data_, f, k_factor, quadratic_slots_, a);
    data_.num_inverted = quadratic_data_.num_inverted;
    data_.energy = quadratic_data_.energy;
  } else {
    fem_.AddForceAndStiffness(x, data_, f, k_factor, slots_, a);
  }
  AddNodalForces(x, f);
  AddContactStiffness(k_factor, interaction_k_factor < 0 ? k_factor : interaction_k_factor, a);
}

void SoftBody::ComputeForceAndStiffness(const Eigen::VectorXd& x, Eigen::VectorXd& f,
                                        double k_factor, BlockSparseMatrix& a, ThreadPool* pool,
                                        double interaction_k_factor) {
  if (pool == nullptr || pool->size() == 1 || quadratic_ || hyperelastic_) {
    ComputeForceAndStiffness(x, f, k_factor, a, interaction_k_factor);
    return;
  }
  PLIANT_ASSERT(x.size() == num_dofs() && f.size() == num_dofs());
  PLIANT_ASSERT(a.num_blocks() == pattern_.num_blocks());
  if (schedule_.num_threads() != pool->size())  // once per pool size (allocates)
    schedule_ = fem_.MakeElementSchedule(pool->size(), slots_, a.num_blocks());
  fem_.SetForceAndStiffness(x, data_, f, k_factor, slots_, a, pool, &schedule_);
  AddNodalForces(x, f);
  AddContactStiffness(k_factor, interaction_k_factor < 0 ? k_factor : interaction_k_factor, a);
}

void SoftBody::AddNodalForces(const Eigen::VectorXd& x, Eigen::VectorXd& f) {
  double energy = data_.energy;
  if (gravity_enabled_) {
    for (int i = 0; i < num_nodes(); ++i) {
      f.segment<3>(3 * i) += mass_[3 * i] * gravity_;
      energy -= mass_[3 * i] * gravity_.dot(x.segment<3>(3 * i));
    }
  }
  for (const PointForce& p : point_forces_) {
    f.segment<3>(3 * p.node) += p.force;
    energy -= p.force.dot(x.segment<3>(3 * p.node));
  }
  contact_nodes_.clear();
  contact_force_.setZero();
  if (plane_) {
    const Vec3& n = plane_->normal;
    for (int i = 0; i < num_nodes(); ++i) {
      const double depth = plane_->offset - n.dot(x.segment<3>(3 * i));
      if (depth >= 0) {
        const Vec3 fi = plane_->stiffness * depth * n;
        f.segment<3>(3 * i) += fi;
        contact_force_ += fi;
        contact_nodes_.push_back(i);
        energy += 0.5 * plane_->stiffness * depth * depth;
      }
    }
  }
  for (BodyInteraction* interaction : interactions_) energy += interaction->AddForce(x, f);
  potential_energy_ = energy;
  num_contacts_ = static_cast<int>(contact_nodes_.size());
  ProjectFixed(f);
}

void SoftBody::AssembleStiffness(double k_factor, TangentKind kind, BlockSparseMatrix& a) const {
  PLIANT_ASSERT(a.num_blocks() == pattern_.num_blocks());
  a.SetZero();
  if (hyperelastic_)
    hyperelastic_->AddStiffness(hyperelastic_data_, kind, k_factor, hyperelastic_slots_, a);
  else if (quadratic_)
    quadratic_->AddStiffness(quadratic_data_, kind, k_factor, quadratic_slots_, a);
  else
    fem_.AddStiffness(data_, kind, k_factor, slots_, a);
  AddContactStiffness(k_factor, k_factor, a);
}

void SoftBody::AddInteractionDamping(const Eigen::VectorXd& v, Eigen::VectorXd& f,
                                     double c_factor, BlockSparseMatrix& a) const {
  for (const BodyInteraction* interaction : interactions_) interaction->AddDamping(v, f, c_factor, a);
  ProjectFixed(f);
}

void SoftBody::AddContactStiffness(double k_factor, double interaction_k_factor,
                                   BlockSparseMatrix& a) const {
  for (const BodyInteraction* interaction : interactions_)
    interaction->AddStiffness(interaction_k_factor, a);
  if (!plane_) return;
  const Vec3& n = plane_->normal;
  const Mat3 k = (k_factor * plane_->stiffness) * n * n.transpose();
  for (int i : contact_nodes_) {
    double* b = a.block(a.diagonal_block(i));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) b[3 * r + c] += k(r, c);
  }
}

void SoftBody::FinishSystem(double m_factor, BlockSparseMatrix& a) const {
  if (m_factor != 0) {
    for (int i = 0; i < num_nodes(); ++i) {
      double* b = a.block(a.diagonal_block(i));
      const double m = m_factor * mass_[3 * i];
      b[0] += m;
      b[4] += m;
      b[8] += m;
    }
  }
  a.ApplyFixedDofs(fixed_);
}

void SoftBody::ProjectFixed(Eigen::VectorXd& v) const {
  for (int d : fixed_) v[d] = 0;
}

}  // namespace pliant::fem

// A deformable body: the constant model (rest shape, topology, material, masses, boundary
// conditions) and the evaluation of its forces and tangent matrices at a state. The state
// that a step changes (positions, velocities) lives apart, in SoftBodyState; the per-step
// caches (element rotations, contact flags) are the body's workspace.
//
// Sign convention: forces f(x, v) in N; the stiffness is K = -df/dx (N/m), symmetric positive
// semidefinite for the corotational tangent. Vectors are 3N, node-major.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <vector>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/body_interaction.h"
#include "pliant/fem/boundary_conditions.h"
#include "pliant/fem/hyperelastic_tetrahedron_fem.h"
#include "pliant/fem/quadratic_tetrahedron_fem.h"
#include "pliant/fem/tet_mesh.h"
#include "pliant/fem/tetrahedron_fem.h"
#include "pliant/fem/thread_pool.h"

namespace pliant::fem {

/// What a step changes.
struct SoftBodyState {
  Eigen::VectorXd x;  ///< 3N positions (m)
  Eigen::VectorXd v;  ///< 3N velocities (m/s)
  double time = 0;    ///< s
};

class SoftBody {
 public:
  /// node_mass: #V masses (kg), e.g. LumpedMassFromDensity. Throws core::InputError on bad input.
  /// A quadratic mesh (mesh.quadratic()) gets 10-node elements (QuadraticTetFem): fem() is then
  /// the linear model of the corner tetrahedra, kept for validation and the rest positions, and
  /// quadratic() the model that gives the forces and tangents (serial element pass). A
  /// hyperelastic law (fem.law) gets HyperelasticTetFem elements of the mesh's order, which
  /// then give the forces and tangents (serial element pass; kExact its exact tangent,
  /// kCorotational its projected positive semidefinite one).
  SoftBody(const TetMesh& mesh, const TetFemParameters& fem, const Eigen::VectorXd& node_mass);

  // Configuration, before stepping.
  /// Fixed nodes (all three axes); replaces any previous fixed set. Throws core::InputError
  /// for a bad index.
  void SetFixedNodes(const std::vector<int>& nodes);
  /// Fixed scalar dofs 3 node + axis (SOFA's PartialFixedConstraint); adds to the fixed set.
  void AddFixedDofs(const std::vector<int>& dofs);
  void SetPointForces(std::vector<PointForce> forces);
  void SetGravity(const Vec3& gravity, bool enabled = true);  ///< m/s^2, acts through the mass
  void SetPlane(std::optional<PenaltyPlane> plane);
  /// Forces of another module evaluated with the body's (contact responses); not owned, must
  /// outlive the body's use. Replaces any previous list.
  void SetInteractions(std::vector<BodyInteraction*> interactions) {
    interactions_ = std::move(interactions);
  }
  /// New moduli / Poisson ratio, same mesh and method (TetrahedronFem::SetMaterial).
  void SetMaterial(const TetFemParameters& fem) {
    TetFemParameters linear = fem;
    linear.law = MaterialLaw::kCorotated;
    fem_.SetMaterial(linear);
    if (quadratic_) quadratic_->SetMaterial(fem);
    if (hyperelastic_) hyperelastic_->SetMaterial(fem);
  }

  int num_nodes() const { return fem_.num_nodes(); }
  int num_dofs() const { return 3 * fem_.num_nodes(); }
  const TetrahedronFem& fem() const { return fem_; }
  const TetFemData& fem_data() const { return data_; }
  /// The quadratic elements, or null for linear ones.
  const QuadraticTetFem* quadratic() const { return quadratic_ ? &*quadratic_ : nullptr; }
  /// The hyperelastic elements, or null for the corotated law.
  const HyperelasticTetFem* hyperelastic() const {
    return hyperelastic_ ? &*hyperelastic_ : nullptr;
  }
  /// True when the elastic forces derive from an energy (every law and method but `large`).
  bool conservative() const { return hyperelastic_ || fem_.method() != FemMethod::kLarge; }
  const Eigen::VectorXd& mass() const { return mass_; }          ///< 3N diagonal of M (kg)
  const std::vector<int>& fixed_dofs() const { return fixed_; }  ///< sorted scalar dofs
  const std::vector<PointForce>& point_forces() const { return point_forces_; }
  const std::optional<PenaltyPlane>& plane() const { return plane_; }
  /// Gravity + point forces (N), the load that contact and elasticity balance at rest.
  Eigen::VectorXd ExternalLoad() const;

  SoftBodyState RestState() const;  ///< x = rest positions, v = 0

  /// f = elastic + gravity + point forces + contact + interactions at x (3N), updating the rotations and
  /// contact set (nodes at depth >= 0, touching included so that the tangent sees the plane)
  /// used by the next AssembleStiffness. Fixed dofs are zeroed. No allocation.
  void ComputeForce(const Eigen::VectorXd& x, Eigen::VectorXd& f);
  /// ComputeForce and AssembleStiffness(k_factor, kCorotational, a) in one element pass. The
  /// interactions' stiffness enters with `interaction_k_factor` (negative: k_factor): the
  /// implicit-Euler solvers give them h^2 without the Rayleigh stiffness term, which would damp
  /// the absolute velocity of nodes that a moving shape carries along (interactions damp the
  /// relative velocity themselves, AddInteractionDamping).
  void ComputeForceAndStiffness(const Eigen::VectorXd& x, Eigen::VectorXd& f, double k_factor,
                                BlockSparseMatrix& a, double interaction_k_factor = -1);
  /// The same with the element pass (and the zeroing of f and a) on a pool's threads; pool
  /// null or of one thread: the serial pass above. The same result exactly.
  void ComputeForceAndStiffness(const Eigen::VectorXd& x, Eigen::VectorXd& f, double k_factor,
                                BlockSparseMatrix& a, ThreadPool* pool,
                                double interaction_k_factor = -1);
  /// The interactions' damping at velocities v (3N, m/s), at the x of the last force pass:
  /// f += their damping forces (N), a += c_factor C (C = -df/dv). Fixed dofs of f are zeroed.
  void AddInteractionDamping(const Eigen::VectorXd& v, Eigen::VectorXd& f, double c_factor,
                             BlockSparseMatrix& a) const;
  /// Total potential energy (J) at the x of the last ComputeForce: elastic + contact
  /// (k d^2 / 2) - loads . x (gravity and point forces, dead loads). Its gradient is -f.
  /// Meaningless for method `large` (not conservative).
  double potential_energy() const { return potential_energy_; }
  /// Total contact force of the last ComputeForce (N).
  const Vec3& contact_force() const { return contact_force_; }
  int num_contacts() const { return num_contacts_; }

  /// A matrix with the body's pattern (allocates; do it once).
  BlockSparseMatrix MakeMatrix() const { return pattern_; }
  /// A = k_factor K (K of the last ComputeForce, elastic + contact), overwriting A.
  void AssembleStiffness(double k_factor, TangentKind kind, BlockSparseMatrix& a) const;
  /// A += m_factor M, then rows/columns of fixed nodes replaced by the identity.
  void FinishSystem(double m_factor, BlockSparseMatrix& a) const;
  /// Zeroes the fixed dofs of a 3N vector.
  void ProjectFixed(Eigen::VectorXd& v) const;

 private:
  void AddNodalForces(const Eigen::VectorXd& x, Eigen::VectorXd& f);
  void AddContactStiffness(double k_factor, double interaction_k_factor,
                           BlockSparseMatrix& a) const;
  TetrahedronFem fem_;
  TetFemData data_;
  std::optional<QuadraticTetFem> quadratic_;
  QuadraticTetData quadratic_data_;
  std::vector<QuadraticScatter> quadratic_slots_;
  std::optional<HyperelasticTetFem> hyperelastic_;
  HyperelasticTetData hyperelastic_data_;
  std::vector<int> hyperelastic_slots_;
  Eigen::VectorXd mass_;
  std::vector<int> fixed_;  // sorted scalar dofs
  std::vector<PointForce> point_forces_;
  Vec3 gravity_ = Vec3::Zero();
  bool gravity_enabled_ = false;
  std::optional<PenaltyPlane> plane_;
  std::vector<BodyInteraction*> interactions_;
  std::vector<int> contact_nodes_;
  Vec3 contact_force_ = Vec3::Zero();
  double potential_energy_ = 0;
  int num_contacts_ = 0;
  BlockSparseMatrix pattern_;
  std::vector<ElementScatter> slots_;
  ElementSchedule schedule_;  // for the last pool size used (empty until then)
};

}  // namespace pliant::fem

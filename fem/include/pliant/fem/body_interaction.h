// Forces that another module adds to a SoftBody's evaluation, inside the solvers' Newton and
// implicit-Euler iterations (contact responses: plugins/contact). The body calls AddForce at
// every force evaluation with the iterate's positions, and AddStiffness when it assembles the
// tangent, so a stiff penalty enters the linear systems as the plane does and stays stable.
#pragma once

#include <Eigen/Core>

#include "pliant/fem/block_sparse_matrix.h"

namespace pliant::fem {

class BodyInteraction {
 public:
  virtual ~BodyInteraction() = default;
  /// f += the interaction's forces at x (3N, N). Returns their potential energy (J), whose
  /// gradient is minus the force (the Newton line search adds it to the body's). Caches what
  /// AddStiffness needs. Must not throw: report problems through the component's status.
  virtual double AddForce(const Eigen::VectorXd& x, Eigen::VectorXd& f) = 0;
  /// a += k_factor K, K = -df/dx at the x of the last AddForce, within the block pattern of the
  /// body's elements (couplings between nodes of one element only).
  virtual void AddStiffness(double k_factor, BlockSparseMatrix& a) const = 0;
  /// The positions a solver's step ended at (3N, m), for what the interaction reports: the
  /// implicit-Euler step evaluates the forces once, where it starts, and its outputs would
  /// otherwise describe that state.
  virtual void AtEndOfStep(const Eigen::VectorXd& x) { (void)x; }
  /// Damping of the interaction at the node velocities v (3N, m/s), at the x of the last
  /// AddForce: f += its forces (N), a += c_factor C with C = -df/dv (the block pattern as
  /// AddStiffness). The implicit-Euler solvers call it each step; none by default.
  virtual void AddDamping(const Eigen::VectorXd& v, Eigen::VectorXd& f, double c_factor,
                          BlockSparseMatrix& a) const {
    (void)v, (void)f, (void)c_factor, (void)a;
  }
};

}  // namespace pliant::fem

// Quadratic (10-node) tetrahedral finite elements, the isotropic "corotated linear" material
// of TetrahedronFem evaluated at each quadrature point.
//
// Element: corners 0..3 (a TetMesh tetrahedron) and mid-edge nodes 4..9 on the edges kTetEdges
// (0 1) (0 2) (0 3) (1 2) (1 3) (2 3) (TetMesh::edge_nodes). In barycentric coordinates L, the
// shape functions are N_i = L_i (2 L_i - 1) at corner i and N_ij = 4 L_i L_j on edge (i j); the
// map X(L) = sum N_a X_a is isoparametric, so curved edges are allowed (a positive Jacobian at
// every quadrature point is required). Integration: the 4-point Gauss rule of degree 2 (L = a at
// one corner, b at the others, a = (5 + 3 sqrt 5) / 20, b = (5 - sqrt 5) / 20, weight V / 4),
// exact for the linear stiffness of straight-edged elements [Zienkiewicz & Taylor, vol. 1,
// table 6.3]; it is the rule CalculiX's C3D10 uses.
//
// At a quadrature point q with shape gradients G_a = dN_a/dX (3-vectors) and weight w_q, for
// current nodes x_a: F = sum_a x_a G_a^T; R by `method` from F (small: I; polar: the polar
// factor, Newton warm-started from the last one; svd: the rotation of the SVD with the sign of
// the smallest singular value flipped when det F < 0); S = sym(R^T F); the energy density is
// mu |S - I|^2 + lambda/2 tr(S - I)^2, P = R (2 mu (S - I) + lambda tr(S - I) I), and the
// nodal forces f_a = -sum_q w_q P G_a. The tangents are those of TetrahedronFem written per
// quadrature point (exact: with the dR term [McAdams et al. 2011]; corotational: R K R^T).
// Method `large` (SOFA's edge frame) belongs to linear elements and is refused.
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>
#include <vector>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/tet_mesh.h"
#include "pliant/fem/tetrahedron_fem.h"

namespace pliant::fem {

inline constexpr int kQuadTetNodes = 10;
inline constexpr int kQuadTetPoints = 4;
inline constexpr int kQuadTetPairs = kQuadTetNodes * (kQuadTetNodes + 1) / 2;  // 55

/// Where one element's 55 blocks go in a BlockSparseMatrix (upper block triangle): `order`
/// lists the local nodes sorted by global index, slot[k] the block of the k-th pair (order[i],
/// order[j]), i <= j, in row-major order of the upper triangle.
struct QuadraticScatter {
  std::array<int, kQuadTetPairs> slot;
  std::array<unsigned char, kQuadTetNodes> order;
};

/// One quadrature point of an element: the shape-function gradients and the weight.
struct QuadraticPoint {
  Eigen::Matrix<double, 3, kQuadTetNodes> grad;  ///< G_a = dN_a/dX as columns (1/m)
  double weight;                                 ///< w_q (m^3)
};

/// The 10 nodes of element e (corners, then the mid-edge nodes of kTetEdges) of a quadratic
/// mesh, checked against the node count; throws core::InputError naming the element.
std::array<int, kQuadTetNodes> QuadraticElementNodes(const TetMesh& mesh, std::size_t e);
/// The element's 4-point Gauss rule at its nodes' rest positions; throws core::InputError when
/// the Jacobian is not positive at a point (an inverted or degenerate element).
std::array<QuadraticPoint, kQuadTetPoints> QuadraticElementPoints(
    const TetMesh& mesh, std::size_t e, const std::array<int, kQuadTetNodes>& nodes);

/// Per-step data: a rotation and stretch per quadrature point (element-major).
struct QuadraticTetData {
  std::vector<Mat3> rotation;           ///< #T x 4 rotations R
  std::vector<Mat3> stretch;            ///< #T x 4 S (polar/svd), for the exact tangent
  int num_inverted = 0;  ///< elements with det F <= 0 at some point, at the last force evaluation
  double energy = 0;                    ///< elastic energy at the last force evaluation (J)
};

class QuadraticTetFem {
 public:
  /// mesh.quadratic() must hold. Validates the indices, the Jacobians (positive at every
  /// quadrature point) and the material (as TetrahedronFem; element_young_modulus has one value
  /// per tetrahedron); throws core::InputError naming the element or the value.
  QuadraticTetFem(const TetMesh& mesh, const TetFemParameters& parameters);
  /// New moduli and Poisson ratio, the same method; validated as the constructor.
  void SetMaterial(const TetFemParameters& parameters);

  int num_nodes() const { return num_nodes_; }
  int num_elements() const { return static_cast<int>(nodes_.size()); }
  FemMethod method() const { return method_; }
  double volume() const;  ///< rest volume (m^3), the sum of the quadrature weights

  QuadraticTetData MakeData() const;
  /// A matrix with the elements' pattern (every node couples to the nodes of its elements).
  BlockSparseMatrix MakePattern() const;
  std::vector<QuadraticScatter> ElementSlots(const BlockSparseMatrix& matrix) const;

  /// f += elastic forces at x (3N), updating data. No allocation.
  void AddForce(const Eigen::VectorXd& x, QuadraticTetData& data, Eigen::VectorXd& f) const;
  /// matrix += scale K at the state of the last AddForce (upper triangle). No allocation.
  void AddStiffness(const QuadraticTetData& data, TangentKind kind, double scale,
                    std::span<const QuadraticScatter> slots, BlockSparseMatrix& matrix) const;
  /// AddForce, then AddStiffness(kCorotational) in the same pass over the elements.
  void AddForceAndStiffness(const Eigen::VectorXd& x, QuadraticTetData& data, Eigen::VectorXd& f,
                            double scale, std::span<const QuadraticScatter> slots,
                            BlockSparseMatrix& matrix) const;
  /// Elastic energy (J) at x.
  double Energy(const Eigen::VectorXd& x) const;

 private:
  using Point = QuadraticPoint;
  template <bool kStiffness>
  void ForceLoop(const Eigen::VectorXd& x, QuadraticTetData& data, Eigen::VectorXd& f,
                 double scale, const QuadraticScatter* slots, BlockSparseMatrix* matrix) const;
  int num_nodes_ = 0;
  FemMethod method_;
  std::vector<std::array<int, kQuadTetNodes>> nodes_;
  std::vector<Point> points_;           // #T x 4
  std::vector<double> lambda_, mu_;     // #T Lame coefficients (Pa)
};

}  // namespace pliant::fem

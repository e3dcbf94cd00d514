// Hyperelastic tetrahedra in the total Lagrangian form: linear (4-node, one quadrature point)
// or quadratic (10-node, QuadraticTetFem's nodes and its 4-point rule) elements with a
// St Venant-Kirchhoff material.
//
// At a quadrature point with shape gradients G_a = dN_a/dX and weight w, for current nodes x_a:
// F = sum_a x_a G_a^T, the Green-Lagrange strain E = (F^T F - I) / 2, the energy density
//
//     psi = mu E:E + lambda/2 tr(E)^2,     S = lambda tr(E) I + 2 mu E,     P = F S
//
// [Bonet & Wood, "Nonlinear Continuum Mechanics for Finite Element Analysis", 2nd ed., 2008,
// sec. 6.4.1], with lambda, mu Lame's coefficients of E and nu. This is the material CalculiX
// takes for *ELASTIC in a geometrically nonlinear step (NLGEOM: second Piola-Kirchhoff stress
// linear in the Green-Lagrange strain), and SOFA's TetrahedronHyperelasticityFEMForceField with
// materialName="StVenantKirchhoff". It agrees with the corotated linear material of
// TetrahedronFem to first order in the strain; at finite strain it is softer in compression
// and stiffer in tension (uniaxial nominal stress E (l^2 - 1) l / 2 at stretch l, so 7 % below
// E (l - 1) at l = 0.95), and it loses stability under compression beyond l = 1/sqrt(3).
//
// Nodal forces f_a = -sum_q w_q P G_a. Tangent K = -df/dx, exact (a Newton solver needs no
// rotation approximation here), block (a, b) per point:
//
//     w [ (G_a^T S G_b) I + lambda (F G_a)(F G_b)^T + mu (F G_b)(F G_a)^T + mu (G_a . G_b) F F^T ]
//
// which is symmetric (K_ba = K_ab^T) but indefinite under a compressive S large enough for the
// geometric term (the first) to outweigh the material ones, as at a Newton iterate that
// overshoots into compression. TangentKind::kCorotational asks for a positive semidefinite
// tangent instead: per quadrature point the 9 x 9 dP/dF with its negative eigenvalues set to
// zero [Teran, Sifakis, Irving & Fedkiw, "Robust quasistatic finite elements and flesh
// simulation", SCA 2005], the fallback of a Newton solver whose factorisation of the exact one
// fails; it equals the exact tangent wherever dP/dF is positive semidefinite (at rest).
#pragma once

#include <Eigen/Core>
#include <span>
#include <string_view>
#include <vector>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/tet_mesh.h"
#include "pliant/fem/tetrahedron_fem.h"

namespace pliant::fem {

/// Per-step data: F at each quadrature point (element-major), for the tangent.
struct HyperelasticTetData {
  std::vector<Mat3> deformation_gradient;  ///< #T x points per element
  int num_inverted = 0;  ///< elements with det F <= 0 at some point, at the last force evaluation
  double energy = 0;     ///< elastic energy at the last force evaluation (J)
};

class HyperelasticTetFem {
 public:
  /// Linear elements for a linear mesh, quadratic ones when mesh.quadratic(). parameters.law
  /// must be a hyperelastic law (not kCorotated). Validates the indices, the elements
  /// (positive Jacobians) and the material as QuadraticTetFem; throws core::InputError naming
  /// the element or the value.
  HyperelasticTetFem(const TetMesh& mesh, const TetFemParameters& parameters);
  /// New moduli and Poisson ratio, the same law; validated as the constructor.
  void SetMaterial(const TetFemParameters& parameters);

  int num_nodes() const { return num_nodes_; }
  int num_elements() const { return static_cast<int>(element_nodes_.size() / nodes_per_element_); }
  int nodes_per_element() const { return nodes_per_element_; }
  MaterialLaw law() const { return law_; }

  HyperelasticTetData MakeData() const;
  /// A matrix with the elements' pattern (every node couples to the nodes of its elements).
  BlockSparseMatrix MakePattern() const;
  /// Where each element's upper-triangle blocks go in `matrix` (once per pattern): for element
  /// e, n (n + 1) / 2 block indices of its node pairs (a, b), a <= b in local order, row-major.
  std::vector<int> ElementSlots(const BlockSparseMatrix& matrix) const;

  /// f += elastic forces at x (3N), updating data. No allocation.
  void AddForce(const Eigen::VectorXd& x, HyperelasticTetData& data, Eigen::VectorXd& f) const;
  /// matrix += scale K at the state of the last AddForce (upper triangle): the exact tangent
  /// (kExact) or the projected one (kCorotational). No allocation.
  void AddStiffness(const HyperelasticTetData& data, TangentKind kind, double scale,
                    std::span<const int> slots, BlockSparseMatrix& matrix) const;
  /// AddForce, then AddStiffness(kExact), in one pass over the elements.
  void AddForceAndStiffness(const Eigen::VectorXd& x, HyperelasticTetData& data,
                            Eigen::VectorXd& f, double scale, std::span<const int> slots,
                            BlockSparseMatrix& matrix) const;
  /// Elastic energy (J) at x.
  double Energy(const Eigen::VectorXd& x) const;

 private:
  template <int kNodes, bool kForce, bool kStiffness>
  void Loop(const Eigen::VectorXd* x, HyperelasticTetData& data, Eigen::VectorXd* f, double scale,
            const int* slots, BlockSparseMatrix* matrix, bool projected) const;
  void Dispatch(const Eigen::VectorXd* x, HyperelasticTetData& data, Eigen::VectorXd* f,
                double scale, const int* slots, BlockSparseMatrix* matrix, bool force,
                bool stiffness, bool projected) const;
  int num_nodes_ = 0;
  int nodes_per_element_ = 4;
  int points_per_element_ = 1;
  MaterialLaw law_;
  std::vector<int> element_nodes_;  // #T x nodes_per_element_
  std::vector<double> grad_;        // #T x points x (3 x nodes_per_element_), column-major
  std::vector<double> weight_;      // #T x points (m^3)
  std::vector<double> lambda_, mu_;  // #T Lame coefficients (Pa)
};

}  // namespace pliant::fem

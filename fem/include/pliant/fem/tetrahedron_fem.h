// Linear tetrahedral finite elements, linear isotropic elasticity in a corotated frame.
//
// Per element e with rest vertices X_0..X_3, rest edge matrix D_m = [X_1-X_0, X_2-X_0, X_3-X_0]
// (3x3), volume V = det(D_m)/6 and shape gradients g_i (g_1..g_3 = rows of D_m^-1,
// g_0 = -(g_1+g_2+g_3)); for current vertices x_i, F = D_s D_m^-1 (3x3). With a rotation R of the
// element (R = I for `small`), the strain is the small strain of the unrotated deformation,
//   eps = sym(R^T F) - I,  sigma = lambda tr(eps) I + 2 mu eps,  P = R sigma,
// and the nodal elastic forces are f_i = -V P g_i (N when E is in Pa and lengths in m). This is
// f_e = -R K_e (R^T x - X) with K_e the linear 12x12 stiffness [Felippa, IFEM ch. 9], the
// corotational formulation of [Müller & Gross 2004] / [Nesme et al. 2005] used by SOFA's
// TetrahedronFEMForceField. The rotation R depends on `method`:
//  - small: R = I (linear elasticity; not invariant under rotation).
//  - large: SOFA's "QR" frame: x axis along edge 01, z along (01 x 02), y = z x x, computed at
//    rest (R0) and now (R1); R = R1^T R0. Not the polar rotation, but cheap and what SOFA uses.
//  - polar: R from the polar decomposition F = R S (Newton on R warm-started from the previous
//    rotation; scaled Newton on F [Higham 1986] when that start is too far).
//  - svd: R = U V^T from F = U Sigma V^T, with the sign of the smallest singular value flipped
//    when det F < 0, so that inverted elements are pushed back [Irving et al. 2004].
// For polar/svd, P is the first Piola stress of Psi(F) = mu |S - I|^2 + lambda/2 tr(S - I)^2
// (the "corotated linear" energy), so forces are conservative and the exact tangent is
//   dP = 2 mu dF + lambda tr(R^T dF) R + (lambda tr(S - I) - 2 mu) dR,  R^T dR = [w]x,
//   w = (tr(S) I - S)^-1 axial(R^T dF - dF^T R)           [McAdams et al. 2011].
// The `corotational` tangent is SOFA's R K_e R^T (no dR term): symmetric positive semidefinite,
// exact at rest and for rigid motions, and the one an implicit Euler step uses to match SOFA.
//
// The model (this class) is constant after construction; TetFemData carries what a step
// changes (rotations, stretches, inverted elements).
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "pliant/fem/block_sparse_matrix.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

class ThreadPool;

using Mat3 = Eigen::Matrix3d;

enum class FemMethod { kSmall, kLarge, kPolar, kSvd };
/// "small", "large", "polar", "svd" (SOFA's names). Throws core::InputError otherwise.
FemMethod ParseFemMethod(std::string_view name);
std::string_view FemMethodName(FemMethod method);

/// The constitutive law. kCorotated: linear elasticity in the element's rotated frame (the
/// methods below; TetrahedronFem, QuadraticTetFem). kStVenantKirchhoff: the second
/// Piola-Kirchhoff stress linear in the Green-Lagrange strain (HyperelasticTetFem).
enum class MaterialLaw { kCorotated, kStVenantKirchhoff };
/// "corotated", "stvenant_kirchhoff" (the field `material`). Throws core::InputError otherwise.
MaterialLaw ParseMaterialLaw(std::string_view name);
std::string_view MaterialLawName(MaterialLaw law);

/// Which tangent stiffness to build.
enum class TangentKind {
  kCorotational,  ///< R K_e R^T (SOFA's); exact for `small`
  kExact,         ///< consistent tangent for small, polar, svd; for large, same as corotational
};

/// Lame's lambda and mu (Pa) of Young's modulus E (Pa) and Poisson's ratio nu.
inline std::pair<double, double> LameCoefficients(double young, double nu) {
  return {young * nu / ((1 + nu) * (1 - 2 * nu)), young / (2 * (1 + nu))};
}

struct TetFemParameters {
  double young_modulus = 1000;  ///< E (Pa), used when element_young_modulus is empty
  double poisson_ratio = 0.4;   ///< nu in (-1, 0.5)
  FemMethod method = FemMethod::kLarge;  ///< the rotation of law kCorotated
  MaterialLaw law = MaterialLaw::kCorotated;
  std::vector<double> element_young_modulus;  ///< optional, #T values of E (Pa)
};

/// Constant per-element data.
struct TetElement {
  Mat3 dm_inv;      ///< D_m^-1 (1/m)
  Mat3 rest_frame;  ///< R0 of method `large` (rows: frame axes in world)
  std::array<int, 4> nodes;
  double volume;      ///< V (m^3)
  double lambda, mu;  ///< Lamé coefficients (Pa)
};

/// Where one element's blocks go in a BlockSparseMatrix (upper block triangle). `order` lists
/// the element's local nodes sorted by global index; slot[k] is the stored block of the pair
/// (order[i], order[j]), i <= j, k running over (0,0) (0,1) (0,2) (0,3) (1,1) (1,2) (1,3) (2,2)
/// (2,3) (3,3). Since n_order[i] <= n_order[j], every element block lands untransposed.
struct ElementScatter {
  std::array<int, 10> slot;
  std::array<unsigned char, 4> order;
};

/// Per-step data of the force field.
struct TetFemData {
  std::vector<Mat3> rotation;           ///< #T element rotations R (rest -> current)
  std::vector<Mat3> stretch;            ///< #T S = R^T F (polar/svd), for the exact tangent
  std::vector<unsigned char> inverted;  ///< #T, 1 where det F <= 0 at the last force evaluation
  int num_inverted = 0;                 ///< elements with det F <= 0 at the last force evaluation
  double energy = 0;  ///< sum V (mu eps:eps + lambda/2 tr(eps)^2) at the last AddForce (J)
};

/// How a pool's threads share the element pass: thread t runs the elements
/// elements[range[t]] .. elements[range[t+1] - 1], ascending. The threads' sets are slabs of
/// the mesh (cut where few nodes are shared), so few elements touch a node that another
/// thread's elements touch too. Nodes touched by one thread only (and blocks with such a node)
/// are written directly; the contributions of the `split` elements to nodes touched by several
/// threads (and to blocks between two such nodes) are buffered and added afterwards in element
/// order. Every sum is then formed in the serial order: the result equals the one-thread
/// result exactly. Also the workspace of the pass (buffers), so one schedule serves one pass at
/// a time.
struct ElementSchedule {
  std::vector<int> elements;     ///< #T: thread 0's elements, then thread 1's, ...
  std::vector<int> range;        ///< num_threads + 1 offsets into elements
  std::vector<int> split_index;  ///< #T: index into split, or -1
  std::vector<int> split;        ///< elements touching a shared node, ascending
  std::vector<unsigned> shared;  ///< per split element: bit a node a, bit 4 + k block pair k
  std::vector<double> buffer, energy;
  std::vector<int> inverted;
  /// What each thread zeroes first, as [begin, end) runs: dof_runs[dof_start[t] ..
  /// dof_start[t + 1]) of f and block_runs[block_start[t] .. block_start[t + 1]) of the matrix
  /// (thread 0 also the entries no element touches); entry num_threads: the shared nodes'
  /// dofs and the buffered blocks, zeroed just before their flush.
  std::vector<int> dof_runs, dof_start, block_runs, block_start;
  int num_threads() const { return range.empty() ? 0 : static_cast<int>(range.size()) - 1; }
};

class TetrahedronFem {
 public:
  /// Validates the mesh (indices, non-degenerate positively oriented tetrahedra) and the
  /// material; throws core::InputError naming the element or the value otherwise.
  TetrahedronFem(const TetMesh& mesh, const TetFemParameters& parameters);
  /// New Young's moduli and Poisson ratio on the same mesh (parameters.method must be the
  /// constructor's): the Lame coefficients and what depends on them, nothing else (no
  /// geometry, no allocation). Validates as the constructor; on error nothing changes.
  void SetMaterial(const TetFemParameters& parameters);

  int num_nodes() const { return num_nodes_; }
  int num_elements() const { return static_cast<int>(elements_.size()); }
  FemMethod method() const { return method_; }
  const std::vector<TetElement>& elements() const { return elements_; }
  const Eigen::VectorXd& rest_positions() const { return rest_; }  ///< 3N (m)

  TetFemData MakeData() const;

  /// f += elastic forces at positions x (3N), updating data's rotations. No allocation.
  void AddForce(const Eigen::VectorXd& x, TetFemData& data, Eigen::VectorXd& f) const;

  /// Each element's scatter into `matrix` (computed once per pattern).
  std::vector<ElementScatter> ElementSlots(const BlockSparseMatrix& matrix) const;

  /// matrix += scale * K, K = -df/dx at the state of the last AddForce (symmetric: the upper
  /// triangle is what is added). No allocation.
  void AddStiffness(const TetFemData& data, TangentKind kind, double scale,
                    std::span<const ElementScatter> slots, BlockSparseMatrix& matrix) const;

  /// AddForce and AddStiffness(kCorotational) in one pass over the elements (the implicit
  /// Euler step's need: element data and rotations are touched once).
  void AddForceAndStiffness(const Eigen::VectorXd& x, TetFemData& data, Eigen::VectorXd& f,
                            double scale, std::span<const ElementScatter> slots,
                            BlockSparseMatrix& matrix) const;
  /// f = the forces and matrix = scale * K (both overwritten; the same values as zeroing both
  /// and calling the above, exactly) on a pool's threads, with a schedule from
  /// MakeElementSchedule(pool->size(), slots, matrix.num_blocks()); serial when pool is null or
  /// has one thread. Each thread zeroes the entries it then writes (kept in its own cache).
  void SetForceAndStiffness(const Eigen::VectorXd& x, TetFemData& data, Eigen::VectorXd& f,
                            double scale, std::span<const ElementScatter> slots,
                            BlockSparseMatrix& matrix, ThreadPool* pool,
                            ElementSchedule* schedule) const;
  ElementSchedule MakeElementSchedule(int num_threads, std::span<const ElementScatter> slots,
                                      int num_blocks) const;

  /// out += scale * K dx with the corotational tangent, matrix-free. No allocation.
  void AddStiffnessProduct(const TetFemData& data, double scale, const Eigen::VectorXd& dx,
                           Eigen::VectorXd& out) const;

  /// Elastic energy (J) at x, for small, polar and svd (conservative); NaN for large.
  double Energy(const Eigen::VectorXd& x) const;

  /// Throws core::InputError unless nu is in (-1, 0.5) and every E (one, or num_elements
  /// values) is positive and finite.
  static void CheckMaterial(const TetFemParameters& parameters, std::size_t num_elements);

 private:
  template <bool kStiffness>
  void ForceLoop(const Eigen::VectorXd& x, TetFemData& data, Eigen::VectorXd& f, double scale,
                 const ElementScatter* slots, BlockSparseMatrix* matrix) const;
  template <bool kStiffness>
  void ForceLoopParallel(const Eigen::VectorXd& x, TetFemData& data, Eigen::VectorXd& f,
                         double scale, const ElementScatter* slots, BlockSparseMatrix* matrix,
                         ThreadPool& pool, ElementSchedule& schedule) const;
  // Method `large` in the element's frames, where the edge matrices are upper triangular:
  // R0 D_m = L0 at rest and R1 D_s = L now (R0, R1: SOFA's QR frames), so R^T F = R0^T (L L0^-1)
  // R0, the forces are f_a = -V R1^T sigma0 (R0 g_a) with sigma0 the stress in the rest frame,
  // and R g_a = R1^T (R0 g_a), where the R0 g_a are the rows of L0^-1 (3, 2 and 1 non-zeros).
  struct LargeElement {
    double m[6];                    // L0^-1: m11 m12 m13 m22 m23 m33
    double rest[9];                 // R0, row-major (its rows are the rest frame's axes)
    double volume, lambda_v, mu_v;  // V, lambda V, mu V
    double gg[10];                  // mu V g_a . g_b over the sorted pairs (ElementScatter's order)
    std::array<int, 4> nodes;
    std::array<unsigned char, 4> order;
  };
  template <bool kStiffness, class Sink>
  static int LargeElementForce(const LargeElement& el, const double* xp, double scale,
                               Mat3& rotation, Sink& sink, double& energy);
  void ApplyMaterial(const TetFemParameters& parameters);  // after CheckMaterial
  int num_nodes_ = 0;
  FemMethod method_;
  std::vector<LargeElement> large_;  // method large only
  Eigen::VectorXd rest_;
  std::vector<TetElement> elements_;
};

/// Polar decomposition F = R S of a 3x3 with det F > 0 (scaled Newton, [Higham 1986]).
Mat3 PolarRotation(const Mat3& f);
/// The same rotation by Newton iterations on R started from `guess` (a nearby rotation, e.g.
/// the previous step's); falls back to PolarRotation when the guess is too far.
Mat3 PolarRotationWarm(const Mat3& f, const Mat3& guess);
/// R = U V^T from the SVD, with the smallest singular value's sign flipped when det F < 0 so
/// that R is a rotation; `inverted` tells whether it was flipped.
Mat3 InvertibleRotation(const Mat3& f, bool* inverted);

}  // namespace pliant::fem

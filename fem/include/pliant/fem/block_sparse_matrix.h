// Symmetric sparse matrix of 3x3 blocks with a fixed pattern, upper block triangle stored
// (block CSR over block rows, columns j >= i).
//
// The pattern is the node graph of a tetrahedral mesh: block (i, j) exists when i == j or nodes
// i and j share a tetrahedron. It is built once; each step only overwrites the values, so
// assembly is a scatter into precomputed slots (no search, no allocation). Each block is stored
// row-major (9 doubles); block (j, i), j > i, is the transpose of the stored (i, j). Storing one
// triangle halves the memory traffic of the product, which bounds CG's speed.
// A 3N vector stacks node vectors: entry 3 i + a is component a of node i.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

class ThreadPool;

/// Block rows per chunk of the dot products. A dot product of 3N vectors is formed chunk by
/// chunk: block rows [c C, (c + 1) C) (the last chunk shorter) give 3 partial sums per component
/// in row order and the chunk sum (s0 + s1) + s2; the chunk sums are added in chunk order. The
/// order does not depend on the thread count: a thread owns whole chunks (PlanThreads) and
/// writes their sums, every thread then adds them all, so 1, 2 and 3 threads agree exactly.
/// 64: the sum of all chunks (each thread adds 26 for the 1664-row cantilever) is a short
/// latency chain (~0.1 us per dot), while a thread split rounded to a chunk boundary stays
/// within 32 rows (4 % of a half) of equal block counts; 16 would quadruple the chain, 256
/// allow 15 %.
inline constexpr int kDotChunkRows = 64;
inline int NumDotChunks(int num_block_rows) {
  return (num_block_rows + kDotChunkRows - 1) / kDotChunkRows;
}

/// a . b for 3N vectors in the chunked order above: the order that UpdateMultiplyDot, the CG
/// updates and the threaded CG use too.
double BlockDot(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

class BlockSparseMatrix {
 public:
  BlockSparseMatrix() = default;

  /// Pattern of the node graph of `tetrahedra` over `num_nodes` nodes (every node has its
  /// diagonal block, even if isolated). Values are zero.
  static BlockSparseMatrix FromTetrahedra(int num_nodes, std::span<const Tetra> tetrahedra);
  /// The same for elements of `nodes_per_element` nodes each, listed one after the other in
  /// `element_nodes` (e.g. the 10 nodes of quadratic tetrahedra).
  static BlockSparseMatrix FromElements(int num_nodes, std::span<const int> element_nodes,
                                        int nodes_per_element);

  int num_block_rows() const { return n_; }
  int rows() const { return 3 * n_; }
  int num_blocks() const { return static_cast<int>(col_.size()); }  ///< stored (upper) blocks

  /// Slot of stored block (i, j), i <= j, or -1 when the pattern has no such block.
  int BlockIndex(int i, int j) const;
  int diagonal_block(int i) const { return diag_[i]; }

  const std::vector<int>& row_start() const { return row_start_; }  ///< n + 1 offsets
  const std::vector<int>& block_col() const { return col_; }        ///< column of each slot

  double* block(int k) { return values_.data() + 9 * static_cast<size_t>(k); }
  const double* block(int k) const { return values_.data() + 9 * static_cast<size_t>(k); }
  std::vector<double>& values() { return values_; }
  const std::vector<double>& values() const { return values_; }

  void SetZero();
  /// A += diag(d) for a 3N vector d (e.g. a lumped mass times a factor).
  void AddToDiagonal(const Eigen::VectorXd& d);
  /// Scalar diagonal, 3N.
  Eigen::VectorXd Diagonal() const;
  /// y = A x. Sizes 3N; y must not alias x.
  void Multiply(const Eigen::VectorXd& x, Eigen::VectorXd& y) const;
  /// The conjugate-gradient direction step in one pass over the matrix: p = z + beta p (p = z
  /// when beta = 0), y = A p, and returns p . y in BlockDot's chunked order.
  /// Serial; the result equals that of the separate update, Multiply and BlockDot exactly.
  double UpdateMultiplyDot(const Eigen::VectorXd& z, double beta, Eigen::VectorXd& p,
                           Eigen::VectorXd& y) const;
  /// Prepares Multiply(x, y, pool) for a pool of num_threads: block rows split in contiguous
  /// ranges of about equal block counts, each thread writing only its rows of y. Each split lies
  /// on a dot chunk boundary (a multiple of kDotChunkRows, the nearest in blocks), so every
  /// chunk belongs to one thread; a thread may get no rows on a small matrix.
  void PlanThreads(int num_threads);
  /// y = A x on the pool's threads, equal to the serial product exactly (serial when pool is
  /// null, has one thread, or PlanThreads was not called for its size).
  void Multiply(const Eigen::VectorXd& x, Eigen::VectorXd& y, ThreadPool* pool) const;
  /// Thread t's share of that product (after PlanThreads): y over block rows
  /// [thread_row_begin(t), thread_row_begin(t + 1)), reading x of its rows and of the rows its
  /// rows couple to. When chunk_dots is given, also writes x . y of each of its dot chunks c
  /// (BlockDot's chunk sums) to chunk_dots[c].
  void MultiplyPart(int t, const double* x, double* y, double* chunk_dots = nullptr) const;
  int thread_row_begin(int t) const { return row_split_[t]; }
  int num_planned_threads() const { return static_cast<int>(row_split_.size()) - 1; }
  /// Replaces the rows and columns of the given scalar dofs (3 node + axis) by those of the
  /// identity: the projection of a fixed (Dirichlet) constraint, P A P + (I - P).
  void ApplyFixedDofs(std::span<const int> dofs);
  /// Dense symmetric copy, for tests.
  Eigen::MatrixXd ToDense() const;

 private:
  int n_ = 0;
  std::vector<int> row_start_, col_, diag_;
  std::vector<int> upper_col_start_, upper_col_slot_;  // slots (k, i), k < i, of column i
  std::vector<double> values_;
  // PlanThreads: rows [row_split_[t], row_split_[t + 1]) per thread; split_k_[i] = first slot of
  // row i whose column lies beyond its thread's range; prefix_*: per thread, the (row, slot
  // range) of earlier rows with columns in its range.
  std::vector<int> row_split_, split_k_, prefix_start_, prefix_row_, prefix_k_;
};

}  // namespace pliant::fem

#include "pliant/fem/block_sparse_matrix.h"

#include <algorithm>
#include <cstdlib>
#include <limits>

#include "dot_chunks_internal.h"
#include "pliant/core/error.h"
#include "pliant/fem/thread_pool.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pliant::fem {
namespace {

// The kernels of the symmetric block product, in two lanes (SSE2, the x86-64 baseline; the
// scalar fallback forms the same sums in the same order). A block row i accumulates the
// element-wise products b_rc x_j[c] of its blocks in four lane pairs and one scalar, the flat
// row-major block (b0 b1)(b2 b3)(b4 b5)(b6 b7) b8 against (x0 x1)(x2 x0)(x1 x2)(x0 x1) x2, and
// sums the lanes of each block row once at the end of the row; the transposed product
// y_j += B^T x_i combines the block's rows (b0 b1)(b3 b4)(b6 b7) and b2 b5 b8.
#if defined(__SSE2__)
struct RowSum {
  __m128d a0 = _mm_setzero_pd(), a1 = _mm_setzero_pd(), a2 = _mm_setzero_pd(),
          a3 = _mm_setzero_pd();
  double a8 = 0;
  [[gnu::always_inline]] void AddTo(double* y) const {
    double l0[2], l1[2], l2[2], l3[2];
    _mm_storeu_pd(l0, a0);
    _mm_storeu_pd(l1, a1);
    _mm_storeu_pd(l2, a2);
    _mm_storeu_pd(l3, a3);
    y[0] += (l0[0] + l0[1]) + l1[0];
    y[1] += (l1[1] + l2[0]) + l2[1];
    y[2] += (l3[0] + l3[1]) + a8;
  }
};
struct RowVector {  // x_i, broadcast
  __m128d x0, x1, x2;
  double s0, s1, s2;
  explicit RowVector(const double* x)
      : x0(_mm_set1_pd(x[0])),
        x1(_mm_set1_pd(x[1])),
        x2(_mm_set1_pd(x[2])),
        s0(x[0]),
        s1(x[1]),
        s2(x[2]) {}
};
// sum += B x_j (kTransposed: and y_j += B^T x_i); each block value is loaded once.
template <bool kTransposed>
[[gnu::always_inline]] inline void BlockProduct(const double* __restrict b,
                                                const double* __restrict xj, const RowVector& x,
                                                RowSum& sum, double* __restrict yj) {
  const __m128d b01 = _mm_loadu_pd(b), b23 = _mm_loadu_pd(b + 2), b45 = _mm_loadu_pd(b + 4),
                b67 = _mm_loadu_pd(b + 6);
  const double b8 = b[8];
  const __m128d xa = _mm_loadu_pd(xj), xc = _mm_loadu_pd(xj + 1);
  const __m128d xb = _mm_shuffle_pd(xc, xa, 1);  // (x2, x0)
  sum.a0 = _mm_add_pd(sum.a0, _mm_mul_pd(b01, xa));
  sum.a1 = _mm_add_pd(sum.a1, _mm_mul_pd(b23, xb));
  sum.a2 = _mm_add_pd(sum.a2, _mm_mul_pd(b45, xc));
  sum.a3 = _mm_add_pd(sum.a3, _mm_mul_pd(b67, xa));
  sum.a8 += b8 * _mm_cvtsd_f64(_mm_unpackhi_pd(xc, xc));  // x2
  if constexpr (kTransposed) {
    const __m128d b34 = _mm_shuffle_pd(b23, b45, 1);  // (b3, b4)
    const __m128d v =
        _mm_add_pd(_mm_add_pd(_mm_mul_pd(b01, x.x0), _mm_mul_pd(b34, x.x1)), _mm_mul_pd(b67, x.x2));
    _mm_storeu_pd(yj, _mm_add_pd(_mm_loadu_pd(yj), v));
    const double b2 = _mm_cvtsd_f64(b23), b5 = _mm_cvtsd_f64(_mm_unpackhi_pd(b45, b45));
    yj[2] += (b2 * x.s0 + b5 * x.s1) + b8 * x.s2;
  }
}
#else
struct RowSum {
  double a[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  void AddTo(double* y) const {
    y[0] += (a[0] + a[1]) + a[2];
    y[1] += (a[3] + a[4]) + a[5];
    y[2] += (a[6] + a[7]) + a[8];
  }
};
struct RowVector {
  double s0, s1, s2;
  explicit RowVector(const double* x) : s0(x[0]), s1(x[1]), s2(x[2]) {}
};
template <bool kTransposed>
inline void BlockProduct(const double* __restrict b, const double* __restrict xj,
                         const RowVector& x, RowSum& sum, double* __restrict yj) {
  for (int k = 0; k < 9; ++k) sum.a[k] += b[k] * xj[k % 3];
  if constexpr (kTransposed) {
    const double v0 = (b[0] * x.s0 + b[3] * x.s1) + b[6] * x.s2;
    const double v1 = (b[1] * x.s0 + b[4] * x.s1) + b[7] * x.s2;
    yj[0] += v0;
    yj[1] += v1;
    yj[2] += (b[2] * x.s0 + b[5] * x.s1) + b[8] * x.s2;
  }
}
#endif

// y_j += B^T x_i alone (the transposed products of rows owned by another thread).
inline void TransposedProduct(const double* __restrict b, const RowVector& x,
                              double* __restrict yj) {
  const double v0 = (b[0] * x.s0 + b[3] * x.s1) + b[6] * x.s2;
  const double v1 = (b[1] * x.s0 + b[4] * x.s1) + b[7] * x.s2;
  yj[0] += v0;
  yj[1] += v1;
  yj[2] += (b[2] * x.s0 + b[5] * x.s1) + b[8] * x.s2;
}

}  // namespace

BlockSparseMatrix BlockSparseMatrix::FromTetrahedra(int num_nodes,
                                                    std::span<const Tetra> tetrahedra) {
  static_assert(sizeof(Tetra) == 4 * sizeof(int), "Tetra must be 4 packed ints");
  return FromElements(num_nodes, {tetrahedra.empty() ? nullptr : tetrahedra.front().data(),
                                  4 * tetrahedra.size()},
                      4);
}

BlockSparseMatrix BlockSparseMatrix::FromElements(int num_nodes,
                                                  std::span<const int> element_nodes,
                                                  int nodes_per_element) {
  PLIANT_ASSERT(num_nodes >= 0 && nodes_per_element > 0 &&
                element_nodes.size() % nodes_per_element == 0);
  std::vector<std::vector<int>> adjacency(num_nodes);
  for (int i = 0; i < num_nodes; ++i) adjacency[i].push_back(i);
  const int k = nodes_per_element;
  for (std::size_t e = 0; e < element_nodes.size(); e += k) {
    const int* t = element_nodes.data() + e;
    for (int a = 0; a < k; ++a) {
      PLIANT_ASSERT(t[a] >= 0 && t[a] < num_nodes);
      for (int b = 0; b < k; ++b)
        if (t[b] > t[a]) adjacency[t[a]].push_back(t[b]);
    }
  }
  BlockSparseMatrix m;
  m.n_ = num_nodes;
  m.row_start_.assign(num_nodes + 1, 0);
  for (int i = 0; i < num_nodes; ++i) {
    auto& row = adjacency[i];
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
    m.row_start_[i + 1] = m.row_start_[i] + static_cast<int>(row.size());
  }
  m.col_.reserve(m.row_start_[num_nodes]);
  for (const auto& row : adjacency) m.col_.insert(m.col_.end(), row.begin(), row.end());
  m.diag_.resize(num_nodes);
  for (int i = 0; i < num_nodes; ++i) m.diag_[i] = m.row_start_[i];  // first: j == i
  m.upper_col_start_.assign(num_nodes + 1, 0);
  for (size_t k = 0; k < m.col_.size(); ++k) ++m.upper_col_start_[m.col_[k] + 1];
  for (int i = 0; i < num_nodes; ++i) --m.upper_col_start_[i + 1];  // drop the diagonal
  for (int i = 0; i < num_nodes; ++i) m.upper_col_start_[i + 1] += m.upper_col_start_[i];
  m.upper_col_slot_.resize(m.upper_col_start_[num_nodes]);
  std::vector<int> fill(m.upper_col_start_.begin(), m.upper_col_start_.end() - 1);
  for (int i = 0; i < num_nodes; ++i)
    for (int k = m.row_start_[i] + 1; k < m.row_start_[i + 1]; ++k)
      m.upper_col_slot_[fill[m.col_[k]]++] = k;
  m.values_.assign(9 * m.col_.size(), 0.0);
  return m;
}

int BlockSparseMatrix::BlockIndex(int i, int j) const {
  if (i > j || i < 0 || j >= n_) return -1;
  const auto begin = col_.begin() + row_start_[i], end = col_.begin() + row_start_[i + 1];
  const auto it = std::lower_bound(begin, end, j);
  return (it != end && *it == j) ? static_cast<int>(it - col_.begin()) : -1;
}

void BlockSparseMatrix::SetZero() { std::fill(values_.begin(), values_.end(), 0.0); }

void BlockSparseMatrix::AddToDiagonal(const Eigen::VectorXd& d) {
  PLIANT_ASSERT(d.size() == rows());
  for (int i = 0; i < n_; ++i) {
    double* b = block(diag_[i]);
    b[0] += d[3 * i];
    b[4] += d[3 * i + 1];
    b[8] += d[3 * i + 2];
  }
}

Eigen::VectorXd BlockSparseMatrix::Diagonal() const {
  Eigen::VectorXd d(rows());
  for (int i = 0; i < n_; ++i) {
    const double* b = block(diag_[i]);
    d.segment<3>(3 * i) << b[0], b[4], b[8];
  }
  return d;
}

void BlockSparseMatrix::Multiply(const Eigen::VectorXd& x, Eigen::VectorXd& y) const {
  PLIANT_ASSERT(x.size() == rows() && y.size() == rows() && x.data() != y.data());
  const double* __restrict xv = x.data();
  double* __restrict yv = y.data();
  const double* __restrict v = values_.data();
  const int* __restrict rs = row_start_.data();
  const int* __restrict col = col_.data();
  std::fill_n(yv, 3 * n_, 0.0);
  for (int i = 0; i < n_; ++i) {
    const double* xi = xv + 3 * i;
    const RowVector xr(xi);
    RowSum sum;
    const int begin = rs[i], end = rs[i + 1];
    BlockProduct<false>(v + 9 * static_cast<size_t>(begin), xi, xr, sum, nullptr);
    for (int k = begin + 1; k < end; ++k) {
      const int j = col[k];
      BlockProduct<true>(v + 9 * static_cast<size_t>(k), xv + 3 * j, xr, sum, yv + 3 * j);
    }
    sum.AddTo(yv + 3 * i);
  }
}

double BlockDot(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  PLIANT_ASSERT(a.size() == b.size() && a.size() % 3 == 0);
  const int n_rows = static_cast<int>(a.size() / 3);
  double sum = 0;
  for (int c = 0; c < NumDotChunks(n_rows); ++c)
    sum += internal::ChunkDot(a.data(), b.data(), internal::ChunkBegin(c),
                              internal::ChunkEnd(c, n_rows));
  return sum;
}

double BlockSparseMatrix::UpdateMultiplyDot(const Eigen::VectorXd& z, double beta,
                                            Eigen::VectorXd& p, Eigen::VectorXd& y) const {
  PLIANT_ASSERT(z.size() == rows() && p.size() == rows() && y.size() == rows());
  PLIANT_ASSERT(z.data() != p.data() && p.data() != y.data());
  const double* __restrict zv = z.data();
  double* __restrict pv = p.data();
  double* __restrict yv = y.data();
  const double* __restrict v = values_.data();
  const int* __restrict rs = row_start_.data();
  const int* __restrict col = col_.data();
  std::fill_n(yv, 3 * n_, 0.0);
  // p is updated just ahead of its first use: row i reads p at columns i..col[end - 1].
  int ready = 0;
  auto update_to = [&](int last) {
    if (beta == 0) {
      for (; ready <= last; ++ready)
        for (int c = 0; c < 3; ++c) pv[3 * ready + c] = zv[3 * ready + c];
    } else {
      for (; ready <= last; ++ready)
        for (int c = 0; c < 3; ++c)
          pv[3 * ready + c] = zv[3 * ready + c] + beta * pv[3 * ready + c];
    }
  };
  double dot = 0;  // BlockDot's chunked order
  for (int c = 0; c < NumDotChunks(n_); ++c) {
    double s0 = 0, s1 = 0, s2 = 0;
    const int chunk_end = internal::ChunkEnd(c, n_);
    for (int i = internal::ChunkBegin(c); i < chunk_end; ++i) {
      const int begin = rs[i], end = rs[i + 1];
      update_to(col[end - 1]);
      const double* xi = pv + 3 * i;
      const RowVector xr(xi);
      RowSum sum;
      BlockProduct<false>(v + 9 * static_cast<size_t>(begin), xi, xr, sum, nullptr);
      for (int k = begin + 1; k < end; ++k) {
        const int j = col[k];
        BlockProduct<true>(v + 9 * static_cast<size_t>(k), pv + 3 * j, xr, sum, yv + 3 * j);
      }
      double* yi = yv + 3 * i;
      sum.AddTo(yi);  // y_i is final: the rows above added their transposed products already
      s0 += xi[0] * yi[0];
      s1 += xi[1] * yi[1];
      s2 += xi[2] * yi[2];
    }
    dot += (s0 + s1) + s2;
  }
  return dot;
}

void BlockSparseMatrix::PlanThreads(int num_threads) {
  PLIANT_ASSERT(num_threads >= 1);
  const int t_count = num_threads;
  row_split_.assign(t_count + 1, n_);
  row_split_[0] = 0;
  // Split s: the dot chunk boundary (or n) whose block count is nearest s / t_count of all.
  const long total = row_start_[n_];
  for (int s = 1; s < t_count; ++s) {
    long best_error = std::numeric_limits<long>::max();
    for (int b = 0;; b = std::min(b + kDotChunkRows, n_)) {
      const long error = std::labs(static_cast<long>(row_start_[b]) * t_count - total * s);
      if (error < best_error) best_error = error, row_split_[s] = b;
      if (b == n_) break;
    }
  }
  for (int s = 1; s <= t_count; ++s) row_split_[s] = std::max(row_split_[s], row_split_[s - 1]);
  // split_k_[i]: first slot of row i whose column lies beyond its thread's range.
  split_k_.resize(n_);
  for (int s = 0; s < t_count; ++s) {
    const int hi = row_split_[s + 1];
    for (int i = row_split_[s]; i < hi; ++i) {
      int k = row_start_[i] + 1;
      while (k < row_start_[i + 1] && col_[k] < hi) ++k;
      split_k_[i] = k;
    }
  }
  // Per thread, the slots (k) of earlier rows whose columns fall in its range, row by row in
  // ascending order: the transposed products the thread adds first (as the serial loop does).
  prefix_start_.assign(t_count + 1, 0);
  prefix_row_.clear();
  prefix_k_.clear();
  for (int s = 0; s < t_count; ++s) {
    const int lo = row_split_[s], hi = row_split_[s + 1];
    for (int i = 0; i < lo; ++i) {
      int k = row_start_[i] + 1;
      while (k < row_start_[i + 1] && col_[k] < lo) ++k;
      int k_end = k;
      while (k_end < row_start_[i + 1] && col_[k_end] < hi) ++k_end;
      if (k_end > k) {
        prefix_row_.push_back(i);
        prefix_k_.push_back(k);
        prefix_k_.push_back(k_end);
      }
    }
    prefix_start_[s + 1] = static_cast<int>(prefix_row_.size());
  }
}

void BlockSparseMatrix::Multiply(const Eigen::VectorXd& x, Eigen::VectorXd& y,
                                 ThreadPool* pool) const {
  if (pool == nullptr || pool->size() == 1 ||
      static_cast<int>(row_split_.size()) != pool->size() + 1) {
    Multiply(x, y);
    return;
  }
  PLIANT_ASSERT(x.size() == rows() && y.size() == rows() && x.data() != y.data());
  const double* xv = x.data();
  double* yv = y.data();
  pool->Run([&](int t) { MultiplyPart(t, xv, yv); });
}

void BlockSparseMatrix::MultiplyPart(int t, const double* xv, double* yv,
                                     double* chunk_dots) const {
  const double* v = values_.data();
  // Thread t owns y over its block rows. Every entry receives the same terms in the same order
  // as in the serial loop (transposed products of the rows above, ascending, then its own row),
  // so the result is the serial one exactly; the transposed products of rows above its range
  // are recomputed by the thread (a band of rows, a few percent of the work).
  const int lo = row_split_[t], hi = row_split_[t + 1];
  std::fill(yv + 3 * lo, yv + 3 * hi, 0.0);
  for (int p = prefix_start_[t]; p < prefix_start_[t + 1]; ++p) {
    const int i = prefix_row_[p];
    const RowVector xr(xv + 3 * i);
    for (int k = prefix_k_[2 * p]; k < prefix_k_[2 * p + 1]; ++k)
      TransposedProduct(v + 9 * static_cast<size_t>(k), xr, yv + 3 * col_[k]);
  }
  // The rows are whole dot chunks (PlanThreads): chunk by chunk, as UpdateMultiplyDot.
  for (int c = NumDotChunks(lo); c < NumDotChunks(hi); ++c) {
    double s0 = 0, s1 = 0, s2 = 0;
    const int chunk_end = internal::ChunkEnd(c, n_);
    for (int i = internal::ChunkBegin(c); i < chunk_end; ++i) {
      const double* xi = xv + 3 * i;
      const RowVector xr(xi);
      RowSum sum;
      BlockProduct<false>(v + 9 * static_cast<size_t>(row_start_[i]), xi, xr, sum, nullptr);
      const int split = split_k_[i], end = row_start_[i + 1];
      int k = row_start_[i] + 1;
      for (; k < split; ++k) {
        const int j = col_[k];
        BlockProduct<true>(v + 9 * static_cast<size_t>(k), xv + 3 * j, xr, sum, yv + 3 * j);
      }
      for (; k < end; ++k)  // columns of later threads: their transposed terms are theirs
        BlockProduct<false>(v + 9 * static_cast<size_t>(k), xv + 3 * col_[k], xr, sum, nullptr);
      double* yi = yv + 3 * i;
      sum.AddTo(yi);  // y_i is final: the rows above added their transposed products already
      if (chunk_dots) {
        s0 += xi[0] * yi[0];
        s1 += xi[1] * yi[1];
        s2 += xi[2] * yi[2];
      }
    }
    if (chunk_dots) chunk_dots[c] = (s0 + s1) + s2;
  }
}

void BlockSparseMatrix::ApplyFixedDofs(std::span<const int> dofs) {
  for (int d : dofs) {
    const int i = d / 3, a = d % 3;
    PLIANT_ASSERT(i >= 0 && i < n_);
    // Row 3i+a: row a of the stored blocks of block row i (incl. the diagonal block) ...
    for (int k = row_start_[i]; k < row_start_[i + 1]; ++k) {
      double* row = block(k);
      row[3 * a] = row[3 * a + 1] = row[3 * a + 2] = 0;
    }
    // ... column 3i+a: column a of the stored blocks (k, i), k <= i.
    double* diag = block(diag_[i]);
    diag[a] = diag[3 + a] = diag[6 + a] = 0;
    for (int s = upper_col_start_[i]; s < upper_col_start_[i + 1]; ++s) {
      double* col = block(upper_col_slot_[s]);
      col[a] = col[3 + a] = col[6 + a] = 0;
    }
  }
  for (int d : dofs) block(diag_[d / 3])[4 * (d % 3)] = 1.0;
}

Eigen::MatrixXd BlockSparseMatrix::ToDense() const {
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(rows(), rows());
  for (int i = 0; i < n_; ++i)
    for (int k = row_start_[i]; k < row_start_[i + 1]; ++k)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
          a(3 * i + r, 3 * col_[k] + c) = block(k)[3 * r + c];
          a(3 * col_[k] + c, 3 * i + r) = block(k)[3 * r + c];
        }
  return a;
}

}  // namespace pliant::fem

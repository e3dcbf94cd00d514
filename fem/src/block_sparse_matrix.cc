#include "pliant/fem/block_sparse_matrix.h"

#include <algorithm>

#include "pliant/core/error.h"
#include "pliant/fem/thread_pool.h"

namespace pliant::fem {

BlockSparseMatrix BlockSparseMatrix::FromTetrahedra(int num_nodes,
                                                    std::span<const Tetra> tetrahedra) {
  PLIANT_ASSERT(num_nodes >= 0);
  std::vector<std::vector<int>> adjacency(num_nodes);
  for (int i = 0; i < num_nodes; ++i) adjacency[i].push_back(i);
  for (const Tetra& t : tetrahedra) {
    for (int a = 0; a < 4; ++a) {
      PLIANT_ASSERT(t[a] >= 0 && t[a] < num_nodes);
      for (int b = 0; b < 4; ++b)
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
  const double* xv = x.data();
  double* yv = y.data();
  const double* v = values_.data();
  std::fill_n(yv, 3 * n_, 0.0);
  for (int i = 0; i < n_; ++i) {
    const double x0 = xv[3 * i], x1 = xv[3 * i + 1], x2 = xv[3 * i + 2];
    const double* d = v + 9 * static_cast<size_t>(row_start_[i]);
    double y0 = d[0] * x0 + d[1] * x1 + d[2] * x2;
    double y1 = d[3] * x0 + d[4] * x1 + d[5] * x2;
    double y2 = d[6] * x0 + d[7] * x1 + d[8] * x2;
    for (int k = row_start_[i] + 1; k < row_start_[i + 1]; ++k) {
      const double* b = v + 9 * static_cast<size_t>(k);
      const double* xj = xv + 3 * col_[k];
      double* yj = yv + 3 * col_[k];
      y0 += b[0] * xj[0] + b[1] * xj[1] + b[2] * xj[2];
      y1 += b[3] * xj[0] + b[4] * xj[1] + b[5] * xj[2];
      y2 += b[6] * xj[0] + b[7] * xj[1] + b[8] * xj[2];
      yj[0] += b[0] * x0 + b[3] * x1 + b[6] * x2;
      yj[1] += b[1] * x0 + b[4] * x1 + b[7] * x2;
      yj[2] += b[2] * x0 + b[5] * x1 + b[8] * x2;
    }
    yv[3 * i] += y0;
    yv[3 * i + 1] += y1;
    yv[3 * i + 2] += y2;
  }
}

void BlockSparseMatrix::PlanThreads(int num_threads) {
  PLIANT_ASSERT(num_threads >= 1);
  const int t_count = num_threads;
  row_split_.assign(t_count + 1, n_);
  row_split_[0] = 0;
  const long total = row_start_[n_];
  int t = 1;
  for (int i = 0; i < n_ && t < t_count; ++i)
    while (t < t_count && static_cast<long>(row_start_[i]) * t_count >= total * t)
      row_split_[t++] = i;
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
  const double* v = values_.data();
  // Thread t owns y over its block rows. Every entry receives the same terms in the same order
  // as in the serial loop (transposed products of the rows above, ascending, then its own row),
  // so the result is the serial one exactly; the transposed products of rows above its range
  // are recomputed by the thread (a band of rows, a few percent of the work).
  pool->Run([&](int t) {
    const int lo = row_split_[t], hi = row_split_[t + 1];
    std::fill(yv + 3 * lo, yv + 3 * hi, 0.0);
    for (int p = prefix_start_[t]; p < prefix_start_[t + 1]; ++p) {
      const int i = prefix_row_[p];
      const double x0 = xv[3 * i], x1 = xv[3 * i + 1], x2 = xv[3 * i + 2];
      for (int k = prefix_k_[2 * p]; k < prefix_k_[2 * p + 1]; ++k) {
        const double* b = v + 9 * static_cast<size_t>(k);
        double* yj = yv + 3 * col_[k];
        yj[0] += b[0] * x0 + b[3] * x1 + b[6] * x2;
        yj[1] += b[1] * x0 + b[4] * x1 + b[7] * x2;
        yj[2] += b[2] * x0 + b[5] * x1 + b[8] * x2;
      }
    }
    for (int i = lo; i < hi; ++i) {
      const double x0 = xv[3 * i], x1 = xv[3 * i + 1], x2 = xv[3 * i + 2];
      const double* d = v + 9 * static_cast<size_t>(row_start_[i]);
      double y0 = d[0] * x0 + d[1] * x1 + d[2] * x2;
      double y1 = d[3] * x0 + d[4] * x1 + d[5] * x2;
      double y2 = d[6] * x0 + d[7] * x1 + d[8] * x2;
      const int split = split_k_[i], end = row_start_[i + 1];
      int k = row_start_[i] + 1;
      for (; k < split; ++k) {
        const double* b = v + 9 * static_cast<size_t>(k);
        const double* xj = xv + 3 * col_[k];
        double* yj = yv + 3 * col_[k];
        y0 += b[0] * xj[0] + b[1] * xj[1] + b[2] * xj[2];
        y1 += b[3] * xj[0] + b[4] * xj[1] + b[5] * xj[2];
        y2 += b[6] * xj[0] + b[7] * xj[1] + b[8] * xj[2];
        yj[0] += b[0] * x0 + b[3] * x1 + b[6] * x2;
        yj[1] += b[1] * x0 + b[4] * x1 + b[7] * x2;
        yj[2] += b[2] * x0 + b[5] * x1 + b[8] * x2;
      }
      for (; k < end; ++k) {  // columns of later threads: their transposed terms are theirs
        const double* b = v + 9 * static_cast<size_t>(k);
        const double* xj = xv + 3 * col_[k];
        y0 += b[0] * xj[0] + b[1] * xj[1] + b[2] * xj[2];
        y1 += b[3] * xj[0] + b[4] * xj[1] + b[5] * xj[2];
        y2 += b[6] * xj[0] + b[7] * xj[1] + b[8] * xj[2];
      }
      yv[3 * i] += y0;
      yv[3 * i + 1] += y1;
      yv[3 * i + 2] += y2;
    }
  });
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

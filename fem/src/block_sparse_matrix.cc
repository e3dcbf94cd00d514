#include "pliant/fem/block_sparse_matrix.h"

#include <algorithm>

#include "pliant/core/error.h"

namespace pliant::fem {

BlockSparseMatrix BlockSparseMatrix::FromTetrahedra(int num_nodes,
                                                    std::span<const Tetra> tetrahedra) {
  PLIANT_ASSERT(num_nodes >= 0);
  std::vector<std::vector<int>> adjacency(num_nodes);
  for (int i = 0; i < num_nodes; ++i) adjacency[i].push_back(i);
  for (const Tetra& t : tetrahedra) {
    for (int a = 0; a < 4; ++a) {
      PLIANT_ASSERT(t[a] >= 0 && t[a] < num_nodes);
      for (int b = 0; b < 4; ++b) adjacency[t[a]].push_back(t[b]);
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
  for (int i = 0; i < num_nodes; ++i) m.diag_[i] = m.BlockIndex(i, i);
  m.transpose_.resize(m.col_.size());
  for (int i = 0; i < num_nodes; ++i)
    for (int k = m.row_start_[i]; k < m.row_start_[i + 1]; ++k)
      m.transpose_[k] = m.BlockIndex(m.col_[k], i);
  m.values_.assign(9 * m.col_.size(), 0.0);
  return m;
}

int BlockSparseMatrix::BlockIndex(int i, int j) const {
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
  const double* v = values_.data();
  for (int i = 0; i < n_; ++i) {
    double y0 = 0, y1 = 0, y2 = 0;
    for (int k = row_start_[i]; k < row_start_[i + 1]; ++k) {
      const double* b = v + 9 * static_cast<size_t>(k);
      const double* xj = xv + 3 * col_[k];
      y0 += b[0] * xj[0] + b[1] * xj[1] + b[2] * xj[2];
      y1 += b[3] * xj[0] + b[4] * xj[1] + b[5] * xj[2];
      y2 += b[6] * xj[0] + b[7] * xj[1] + b[8] * xj[2];
    }
    y[3 * i] = y0;
    y[3 * i + 1] = y1;
    y[3 * i + 2] = y2;
  }
}

void BlockSparseMatrix::ApplyFixedDofs(std::span<const int> dofs) {
  for (int d : dofs) {
    const int i = d / 3, a = d % 3;
    PLIANT_ASSERT(i >= 0 && i < n_);
    for (int k = row_start_[i]; k < row_start_[i + 1]; ++k) {
      double* row = block(k);
      row[3 * a] = row[3 * a + 1] = row[3 * a + 2] = 0;
      double* col = block(transpose_[k]);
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
        for (int c = 0; c < 3; ++c) a(3 * i + r, 3 * col_[k] + c) = block(k)[3 * r + c];
  return a;
}

}  // namespace pliant::fem

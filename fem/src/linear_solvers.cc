#include "pliant/fem/linear_solvers.h"

#include <cholmod.h>

#include <chrono>
#include <cmath>
#include <vector>

#include "dot_chunks_internal.h"
#include "pliant/core/error.h"
#include "pliant/fem/thread_pool.h"

namespace pliant::fem {

template <class Multiply>
bool ConjugateGradient::Start(const Multiply& multiply, bool with_z, const Eigen::VectorXd& b,
                              Eigen::VectorXd& x, CgResult& result, double* norm_b) {
  const Eigen::Index n = b.size();
  PLIANT_ASSERT(x.size() == n);
  r_.resize(n);
  p_.resize(n);
  q_.resize(n);
  if (with_z) z_.resize(n);
  *norm_b = b.norm();
  if (*norm_b == 0) {
    x.setZero();
    result.converged = true;
    return false;
  }
  if (x.isZero(0)) {
    r_ = b;
  } else {
    multiply(x, q_);
    r_ = b - q_;
  }
  return true;
}

template <class Direction>
CgResult ConjugateGradient::Run(Direction&& direction, const Operator& a,
                                const Operator& preconditioner, const Eigen::VectorXd& b,
                                Eigen::VectorXd& x, const CgOptions& options) {
  const Eigen::Index n = b.size();
  CgResult result;
  double norm_b = 0;
  if (!Start(a, static_cast<bool>(preconditioner), b, x, result, &norm_b)) return result;
  const int n_rows = static_cast<int>(n / 3);
  double rr = BlockDot(r_, r_);
  const double tol2 = options.tolerance * options.tolerance * norm_b * norm_b;
  double rho = 0;
  double* __restrict xp = x.data();
  double* __restrict rp = r_.data();
  const double* __restrict pp = p_.data();
  const double* __restrict qp = q_.data();
  for (int it = 0; it < options.max_iterations; ++it) {
    if (rr <= tol2) break;
    const Eigen::VectorXd* z = &r_;
    double rho_new = rr;
    if (preconditioner) {
      preconditioner(r_, z_);
      z = &z_;
      rho_new = BlockDot(r_, z_);
    }
    const double beta = it == 0 ? 0.0 : rho_new / rho;
    rho = rho_new;
    // p = z + beta p, q = A p, den = p . q
    const double den = direction(*z, beta);
    if (!(den > options.threshold)) break;
    const double alpha = rho / den;
    rr = 0;  // fused update: one pass over x, r, p, q; |r|^2 in BlockDot's chunked order
    for (int c = 0; c < NumDotChunks(n_rows); ++c)
      rr += internal::UpdateSolutionChunk(alpha, pp, qp, xp, rp, internal::ChunkBegin(c),
                                          internal::ChunkEnd(c, n_rows));
    result.iterations = it + 1;
  }
  result.relative_residual = std::sqrt(rr) / norm_b;
  result.converged = rr <= tol2;
  return result;
}

CgResult ConjugateGradient::Solve(const Operator& a, const Operator& preconditioner,
                                  const Eigen::VectorXd& b, Eigen::VectorXd& x,
                                  const CgOptions& options) {
  PLIANT_ASSERT(b.size() % 3 == 0, "3N vectors");
  auto direction = [&](const Eigen::VectorXd& z, double beta) {
    if (beta == 0) {
      p_ = z;
    } else {
      p_ = z + beta * p_;
    }
    a(p_, q_);
    return BlockDot(p_, q_);
  };
  return Run(direction, a, preconditioner, b, x, options);
}

CgResult ConjugateGradient::Solve(const BlockSparseMatrix& a, bool jacobi, const Eigen::VectorXd& b,
                                  Eigen::VectorXd& x, const CgOptions& options,
                                  ThreadPool* pool) {
  Operator op = [&a, pool](const Eigen::VectorXd& in, Eigen::VectorXd& out) {
    a.Multiply(in, out, pool);
  };
  Operator pre;
  if (jacobi) {
    inv_diag_.resize(a.rows());
    for (int i = 0; i < a.num_block_rows(); ++i) {  // diag(A)^-1 without a temporary
      const double* d = a.block(a.diagonal_block(i));
      inv_diag_.segment<3>(3 * i) << 1 / d[0], 1 / d[4], 1 / d[8];
    }
    pre = [this](const Eigen::VectorXd& in, Eigen::VectorXd& out) {
      out = inv_diag_.cwiseProduct(in);
    };
  }
  if (pool != nullptr && pool->size() > 1 && a.num_planned_threads() == pool->size())
    return SolveThreaded(a, jacobi, b, x, options, *pool);
  // Serial: the direction update, the product and p . q in one pass over the matrix (the same
  // sums as the separate steps above, so one and several threads agree exactly).
  auto direction = [&](const Eigen::VectorXd& z, double beta) {
    return a.UpdateMultiplyDot(z, beta, p_, q_);
  };
  return Run(direction, op, pre, b, x, options);
}

// The iterations of Run with UpdateMultiplyDot, on the pool's threads in one fork-join with 3
// barriers per iteration: thread t updates p, x, r (and z) over its block rows, computes its rows
// of A p (MultiplyPart) and the chunk sums of p . q, r . r (and r . z) of its dot chunks into
// shared arrays. After a barrier every thread adds all chunk sums in chunk order itself: the
// serial sums exactly, and the same alpha, beta and stop decisions in every thread, with no
// barrier to publish them. One array per quantity: p . q is read (after barrier 2) while r . r
// and r . z are written, and each array is rewritten only 2 barriers after its last read.
CgResult ConjugateGradient::SolveThreaded(const BlockSparseMatrix& a, bool jacobi,
                                          const Eigen::VectorXd& b, Eigen::VectorXd& x,
                                          const CgOptions& options, ThreadPool& pool) {
  CgResult result;
  double norm_b = 0;
  auto multiply = [&](const Eigen::VectorXd& in, Eigen::VectorXd& out) {
    a.Multiply(in, out, &pool);
  };
  if (!Start(multiply, jacobi, b, x, result, &norm_b)) return result;
  if (jacobi) z_ = inv_diag_.cwiseProduct(r_);
  const double tol2 = options.tolerance * options.tolerance * norm_b * norm_b;
  const double rr_start = BlockDot(r_, r_);
  const double rho_start = jacobi ? BlockDot(r_, z_) : rr_start;
  const int n_rows = a.num_block_rows(), num_chunks = NumDotChunks(n_rows);
  chunk_sums_.resize(3 * static_cast<size_t>(num_chunks));
  double* pq_sums = chunk_sums_.data();
  double* rr_sums = pq_sums + num_chunks;
  double* rz_sums = rr_sums + num_chunks;
  double* __restrict xp = x.data();
  double* __restrict rp = r_.data();
  double* __restrict pp = p_.data();
  double* __restrict qp = q_.data();
  double* __restrict zp = jacobi ? z_.data() : r_.data();
  const double* __restrict dp = inv_diag_.data();
  double rr_end = rr_start;  // thread 0's rr at exit
  pool.Run([&](int t) {
    const Eigen::Index lo = 3 * static_cast<Eigen::Index>(a.thread_row_begin(t));
    const Eigen::Index hi = 3 * static_cast<Eigen::Index>(a.thread_row_begin(t + 1));
    const int chunk_lo = NumDotChunks(a.thread_row_begin(t));
    const int chunk_hi = NumDotChunks(a.thread_row_begin(t + 1));
    // Every thread's own copy, equal in all threads (the same sums of the same values).
    double rr = rr_start, rho = rho_start, beta = 0;
    for (int it = 0; it < options.max_iterations && !(rr <= tol2); ++it) {
      // p = z + beta p (p = z on the first iteration), own rows.
      if (beta == 0) {
        for (Eigen::Index k = lo; k < hi; ++k) pp[k] = zp[k];
      } else {
        for (Eigen::Index k = lo; k < hi; ++k) pp[k] = zp[k] + beta * pp[k];
      }
      pool.Sync();  // 1: p complete: the products read p beyond the own rows
      a.MultiplyPart(t, pp, qp, pq_sums);
      pool.Sync();  // 2: q (own rows only are read below) and the p . q chunk sums complete
      const double den = internal::SumChunks(pq_sums, num_chunks);
      if (!(den > options.threshold)) break;  // in every thread alike
      const double alpha = rho / den;
      for (int c = chunk_lo; c < chunk_hi; ++c) {
        const int row_lo = internal::ChunkBegin(c), row_hi = internal::ChunkEnd(c, n_rows);
        rr_sums[c] = internal::UpdateSolutionChunk(alpha, pp, qp, xp, rp, row_lo, row_hi);
        if (jacobi) rz_sums[c] = internal::JacobiChunk(dp, rp, zp, row_lo, row_hi);
      }
      pool.Sync();  // 3: the r . r (and r . z) chunk sums complete
      rr = internal::SumChunks(rr_sums, num_chunks);
      if (t == 0) result.iterations = it + 1;
      if (!(rr <= tol2)) {
        const double rho_new = jacobi ? internal::SumChunks(rz_sums, num_chunks) : rr;
        beta = rho_new / rho;
        rho = rho_new;
      }
    }
    if (t == 0) rr_end = rr;
  });
  result.relative_residual = std::sqrt(rr_end) / norm_b;
  result.converged = rr_end <= tol2;
  return result;
}

// ---------------------------------------------------------------------------------------------

struct CholmodSolver::Impl {
  cholmod_common common;
  cholmod_sparse* matrix = nullptr;  // lower triangle, CSC
  cholmod_factor* factor = nullptr;
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  std::vector<long> source;  // CSC entry -> index into the block values
  bool factor_valid = false;

  Impl() {
    cholmod_start(&common);
    common.print = 0;
    common.error_handler = nullptr;
  }
  ~Impl() {
    if (x) cholmod_free_dense(&x, &common);
    if (y) cholmod_free_dense(&y, &common);
    if (e) cholmod_free_dense(&e, &common);
    if (factor) cholmod_free_factor(&factor, &common);
    if (matrix) cholmod_free_sparse(&matrix, &common);
    cholmod_finish(&common);
  }
  void CopyValues(const BlockSparseMatrix& a) {
    const double* v = a.values().data();
    double* out = static_cast<double*>(matrix->x);
    for (size_t k = 0; k < source.size(); ++k) out[k] = v[source[k]];
  }
};

CholmodSolver::CholmodSolver() : impl_(std::make_unique<Impl>()) {}
CholmodSolver::~CholmodSolver() = default;

bool CholmodSolver::analyzed() const { return impl_->factor != nullptr; }
bool CholmodSolver::has_factor() const { return impl_->factor_valid; }
double CholmodSolver::factor_nonzeros() const {
  if (!impl_->factor) return 0;
  return impl_->common.lnz;
}

namespace {
double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

void CholmodSolver::Analyze(const BlockSparseMatrix& a) {
  const auto start = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  if (m.factor) cholmod_free_factor(&m.factor, &m.common);
  if (m.matrix) cholmod_free_sparse(&m.matrix, &m.common);
  m.factor_valid = false;
  // Column j of the lower triangle of a symmetric A is row j's upper part: scalar row
  // r = 3 i + a of block row i, entries of block columns >= i with scalar column >= r.
  const int n = a.rows();
  std::vector<long> col_ptr(n + 1, 0);
  std::vector<int> row_index;
  m.source.clear();
  for (int i = 0; i < a.num_block_rows(); ++i) {
    for (int ra = 0; ra < 3; ++ra) {
      const int r = 3 * i + ra;
      for (int k = a.row_start()[i]; k < a.row_start()[i + 1]; ++k) {
        const int j = a.block_col()[k];
        if (j < i) continue;
        for (int cb = 0; cb < 3; ++cb) {
          const int c = 3 * j + cb;
          if (c < r) continue;
          row_index.push_back(c);
          m.source.push_back(9L * k + 3 * ra + cb);
        }
      }
      col_ptr[r + 1] = static_cast<long>(row_index.size());
    }
  }
  m.matrix = cholmod_allocate_sparse(n, n, row_index.size(), /*sorted=*/1, /*packed=*/1,
                                     /*stype=*/-1, CHOLMOD_REAL, &m.common);
  PLIANT_ASSERT(m.matrix != nullptr, "cholmod_allocate_sparse failed");
  int* p = static_cast<int*>(m.matrix->p);
  int* ri = static_cast<int*>(m.matrix->i);
  for (int c = 0; c <= n; ++c) p[c] = static_cast<int>(col_ptr[c]);
  std::copy(row_index.begin(), row_index.end(), ri);
  m.CopyValues(a);
  // Supernodal LL^T always: BLAS-3 speed on the large systems, and a matrix that is not
  // positive definite is reported (a simplicial LDL^T would silently accept it).
  m.common.supernodal = CHOLMOD_SUPERNODAL;
  m.factor = cholmod_analyze(m.matrix, &m.common);
  PLIANT_ASSERT(m.factor != nullptr, "cholmod_analyze failed, status ", m.common.status);
  ++num_analyses_;
  analysis_seconds_ += SecondsSince(start);
}

bool CholmodSolver::Factorize(const BlockSparseMatrix& a) {
  Impl& m = *impl_;
  if (!m.factor) Analyze(a);
  const auto start = std::chrono::steady_clock::now();
  m.CopyValues(a);
  const int ok = cholmod_factorize(m.matrix, m.factor, &m.common);
  ++num_factorizations_;
  factorization_seconds_ += SecondsSince(start);
  m.factor_valid = ok && m.common.status == CHOLMOD_OK;
  return m.factor_valid;
}

void CholmodSolver::Solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) {
  Impl& m = *impl_;
  PLIANT_ASSERT(m.factor_valid, "CholmodSolver::Solve without a factor");
  PLIANT_ASSERT(b.size() == static_cast<Eigen::Index>(m.matrix->nrow));
  cholmod_dense rhs;
  rhs.nrow = b.size();
  rhs.ncol = 1;
  rhs.nzmax = b.size();
  rhs.d = b.size();
  rhs.x = const_cast<double*>(b.data());
  rhs.z = nullptr;
  rhs.xtype = CHOLMOD_REAL;
  rhs.dtype = CHOLMOD_DOUBLE;
  // cholmod_solve2 reuses x, y, e between calls: no allocation after the first solve.
  cholmod_solve2(CHOLMOD_A, m.factor, &rhs, nullptr, &m.x, nullptr, &m.y, &m.e, &m.common);
  x.resize(b.size());
  std::copy_n(static_cast<const double*>(m.x->x), b.size(), x.data());
}

void CholmodSolver::SolveMany(const Eigen::MatrixXd& b, Eigen::MatrixXd& x) {
  Impl& m = *impl_;
  PLIANT_ASSERT(m.factor_valid, "CholmodSolver::SolveMany without a factor");
  PLIANT_ASSERT(b.rows() == static_cast<Eigen::Index>(m.matrix->nrow));
  x.resize(b.rows(), b.cols());
  if (b.cols() == 0) return;
  cholmod_dense rhs;
  rhs.nrow = b.rows();
  rhs.ncol = b.cols();
  rhs.nzmax = b.size();
  rhs.d = b.rows();  // Eigen's default storage is column-major, as CHOLMOD's
  rhs.x = const_cast<double*>(b.data());
  rhs.z = nullptr;
  rhs.xtype = CHOLMOD_REAL;
  rhs.dtype = CHOLMOD_DOUBLE;
  cholmod_solve2(CHOLMOD_A, m.factor, &rhs, nullptr, &m.x, nullptr, &m.y, &m.e, &m.common);
  const double* out = static_cast<const double*>(m.x->x);
  const Eigen::Index ld = static_cast<Eigen::Index>(m.x->d);
  for (Eigen::Index c = 0; c < b.cols(); ++c)
    std::copy_n(out + c * ld, b.rows(), x.col(c).data());
}

// ---------------------------------------------------------------------------------------------

FactorPcgResult FactorPcgSolver::Solve(const BlockSparseMatrix& a, const Eigen::VectorXd& b,
                                       Eigen::VectorXd& x) {
  FactorPcgResult result;
  x.resize(b.size());
  auto direct = [&]() {
    result.refactorized = true;
    if (!cholmod_.Factorize(a)) {
      result.ok = false;
      refactor_next_ = true;
      return;
    }
    cholmod_.Solve(b, x);
    refactor_next_ = false;
  };
  if (refactor_next_ || !cholmod_.has_factor()) {
    direct();
    return result;
  }
  ConjugateGradient::Operator op = [&a](const Eigen::VectorXd& in, Eigen::VectorXd& out) {
    a.Multiply(in, out);
  };
  ConjugateGradient::Operator pre = [this](const Eigen::VectorXd& in, Eigen::VectorXd& out) {
    cholmod_.Solve(in, out);
  };
  cholmod_.Solve(b, x);  // the old factor's solution is the initial guess
  CgOptions cg{options_.max_iterations, options_.tolerance, 1e-300};
  const CgResult cg_result = cg_.Solve(op, pre, b, x, cg);
  result.iterations = cg_result.iterations;
  result.relative_residual = cg_result.relative_residual;
  if (!cg_result.converged) {
    direct();
    return result;
  }
  if (cg_result.iterations >= options_.refactor_iterations) refactor_next_ = true;
  return result;
}

}  // namespace pliant::fem

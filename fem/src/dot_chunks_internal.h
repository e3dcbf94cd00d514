// The per-chunk kernels of the chunked dot products (kDotChunkRows, block_sparse_matrix.h).
// Each works on the block rows [lo, hi) of one chunk and returns that chunk's sum: 3 partial
// sums per component in row order, then (s0 + s1) + s2. The serial and the threaded CG call the
// same kernels and add the chunk sums in the same order, so they form the same sums.
#pragma once

#include <algorithm>

#include "pliant/fem/block_sparse_matrix.h"

namespace pliant::fem::internal {

/// Block rows of chunk c of n_rows: [ChunkBegin(c), ChunkEnd(c, n_rows)).
inline int ChunkBegin(int c) { return c * kDotChunkRows; }
inline int ChunkEnd(int c, int n_rows) { return std::min((c + 1) * kDotChunkRows, n_rows); }

/// a . b over block rows [lo, hi).
inline double ChunkDot(const double* __restrict a, const double* __restrict b, int lo, int hi) {
  double s0 = 0, s1 = 0, s2 = 0;
  for (long k = 3L * lo; k < 3L * hi; k += 3) {
    s0 += a[k] * b[k];
    s1 += a[k + 1] * b[k + 1];
    s2 += a[k + 2] * b[k + 2];
  }
  return (s0 + s1) + s2;
}

/// The CG solution step over block rows [lo, hi): x += alpha p, r -= alpha q; returns the new
/// r . r there (one pass over x, r, p, q).
inline double UpdateSolutionChunk(double alpha, const double* __restrict p,
                                  const double* __restrict q, double* __restrict x,
                                  double* __restrict r, int lo, int hi) {
  double s0 = 0, s1 = 0, s2 = 0;
  for (long k = 3L * lo; k < 3L * hi; k += 3) {
    for (int c = 0; c < 3; ++c) {
      x[k + c] += alpha * p[k + c];
      r[k + c] -= alpha * q[k + c];
    }
    s0 += r[k] * r[k];
    s1 += r[k + 1] * r[k + 1];
    s2 += r[k + 2] * r[k + 2];
  }
  return (s0 + s1) + s2;
}

/// Jacobi over block rows [lo, hi): z = d r entry-wise; returns r . z there (ChunkDot(r, z)).
inline double JacobiChunk(const double* __restrict d, const double* __restrict r,
                          double* __restrict z, int lo, int hi) {
  double s0 = 0, s1 = 0, s2 = 0;
  for (long k = 3L * lo; k < 3L * hi; k += 3) {
    for (int c = 0; c < 3; ++c) z[k + c] = d[k + c] * r[k + c];
    s0 += r[k] * z[k];
    s1 += r[k + 1] * z[k + 1];
    s2 += r[k + 2] * z[k + 2];
  }
  return (s0 + s1) + s2;
}

/// The dot product from its chunk sums, added in chunk order (as a running sum from 0 would).
inline double SumChunks(const double* chunk_sums, int num_chunks) {
  double sum = 0;
  for (int c = 0; c < num_chunks; ++c) sum += chunk_sums[c];
  return sum;
}

}  // namespace pliant::fem::internal

#include "pliant/fem/tetrahedron_fem.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <tuple>
#include <limits>

#include "pliant/core/error.h"
#include "pliant/fem/thread_pool.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pliant::fem {
namespace {

using Vec3Map = Eigen::Map<Vec3>;
using ConstVec3Map = Eigen::Map<const Vec3>;
using Grad = Eigen::Matrix<double, 3, 4>;

// Shape gradients g_0..g_3 as columns.
inline Grad Gradients(const TetElement& el) {
  Grad g;
  g.rightCols<3>() = el.dm_inv.transpose();
  g.col(0) = -(g.col(1) + g.col(2) + g.col(3));
  return g;
}

// SOFA's `large` frame: rows are the axes built from edges 01 and 02.
inline bool EdgeFrame(const Vec3& e1, const Vec3& e2, Mat3* frame) {
  const Vec3 z = e1.cross(e2);
  const double zn = z.norm(), xn = e1.norm();
  if (!(zn > 0) || !(xn > 0)) return false;
  const Vec3 ex = e1 / xn, ez = z / zn;
  frame->row(0) = ex;
  frame->row(1) = ez.cross(ex);
  frame->row(2) = ez;
  return true;
}

// The 10 block pairs (i, j), i <= j, of positions in ElementScatter::order.
constexpr int kPairI[10] = {0, 0, 0, 0, 1, 1, 1, 2, 2, 3};
constexpr int kPairJ[10] = {0, 1, 2, 3, 1, 2, 3, 2, 3, 3};

// Local nodes sorted by global index (nodes of a valid tetrahedron are distinct).
inline std::array<unsigned char, 4> SortedOrder(const std::array<int, 4>& nodes) {
  std::array<unsigned char, 4> order = {0, 1, 2, 3};
  for (int i = 1; i < 4; ++i)
    for (int j = i; j > 0 && nodes[order[j - 1]] > nodes[order[j]]; --j)
      std::swap(order[j - 1], order[j]);
  return order;
}

inline void ToRowMajor(const Mat3& k, double* v) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v[3 * r + c] = k(r, c);
}

// K_ab = V (lambda h_a h_b^T + mu h_b h_a^T + mu (g_a . g_b) I), h = R g, passed as
// sink.Block(k, K_ab) for the sorted pairs k (a = order[i], b = order[j]).
template <class Sink>
inline void CorotationalBlocks(const TetElement& el, const Mat3& r, double scale,
                               const std::array<unsigned char, 4>& order, Sink& sink) {
  const Grad g = Gradients(el);
  Grad hh;
  hh.noalias() = r * g;
  const double vl = scale * el.volume * el.lambda, vm = scale * el.volume * el.mu;
  int k = 0;
  for (int i = 0; i < 4; ++i) {
    const int a = order[i];
    const Vec3 la = vl * hh.col(a), ma = vm * hh.col(a);
    for (int j = i; j < 4; ++j, ++k) {
      const int b = order[j];
      Mat3 kab = la * hh.col(b).transpose() + hh.col(b) * ma.transpose();
      kab.diagonal().array() += vm * g.col(a).dot(g.col(b));
      double v[9];
      ToRowMajor(kab, v);
      sink.Block(k, v);
    }
  }
}

// b[0..8] += v[0..8].
[[gnu::always_inline]] inline void Add9(double* __restrict b, const double* __restrict v) {
#if defined(__SSE2__)
  _mm_storeu_pd(b, _mm_add_pd(_mm_loadu_pd(b), _mm_loadu_pd(v)));
  _mm_storeu_pd(b + 2, _mm_add_pd(_mm_loadu_pd(b + 2), _mm_loadu_pd(v + 2)));
  _mm_storeu_pd(b + 4, _mm_add_pd(_mm_loadu_pd(b + 4), _mm_loadu_pd(v + 4)));
  _mm_storeu_pd(b + 6, _mm_add_pd(_mm_loadu_pd(b + 6), _mm_loadu_pd(v + 6)));
  b[8] += v[8];
#else
  for (int i = 0; i < 9; ++i) b[i] += v[i];
#endif
}

// v = la hb^T + hb ma^T + c I (row-major), la, ma, hb padded to 4: a block of the large path.
// The SSE2 pairs form each entry as the scalar loop does (two products, one sum).
[[gnu::always_inline]] inline void LargeBlock(const double* la, const double* ma, const double* hb,
                                              double c, double* v) {
#if defined(__SSE2__)
  const __m128d h01 = _mm_loadu_pd(hb), h12 = _mm_loadu_pd(hb + 1);
  const __m128d h20 = _mm_shuffle_pd(h12, h01, 1);
  const __m128d m01 = _mm_loadu_pd(ma), m12 = _mm_loadu_pd(ma + 1);
  const __m128d m20 = _mm_shuffle_pd(m12, m01, 1);
  const __m128d l01 = _mm_loadu_pd(la);
  const __m128d cc = _mm_set_sd(c);
  _mm_storeu_pd(v, _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_set1_pd(la[0]), h01),
                                         _mm_mul_pd(_mm_set1_pd(hb[0]), m01)),
                              cc));
  _mm_storeu_pd(v + 2, _mm_add_pd(_mm_mul_pd(l01, h20), _mm_mul_pd(h01, m20)));
  _mm_storeu_pd(v + 4, _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_set1_pd(la[1]), h12),
                                             _mm_mul_pd(_mm_set1_pd(hb[1]), m12)),
                                  cc));
  _mm_storeu_pd(v + 6, _mm_add_pd(_mm_mul_pd(_mm_set1_pd(la[2]), h01),
                                  _mm_mul_pd(_mm_set1_pd(hb[2]), m01)));
  v[8] = (la[2] * hb[2] + hb[2] * ma[2]) + c;
#else
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) v[3 * r + q] = la[r] * hb[q] + hb[r] * ma[q];
  v[0] += c;
  v[4] += c;
  v[8] += c;
#endif
}

// The exact corotated tangent of one element (polar, svd):
//   K_ab = V (2 mu (g_a . g_b) I + lambda h_a h_b^T + c G_a M^-1 G_b^T),  h = R g,
// G_a = R [g_a]x, M = tr(S) I - S, c = lambda tr(S - I) - 2 mu: the dR term of the header's
// dP, written per block (dR g_a = -R [g_a]x w, w = -M^-1 G_b^T dx_b). Since R [g]x = [R g]x R,
// G_a M^-1 G_b^T = [h_a]x N [h_b]x^T with N = R M^-1 R^T, formed once per element.
template <class Sink>
inline void ExactBlocks(const TetElement& el, const Mat3& r, const Mat3& s, double scale,
                        const std::array<unsigned char, 4>& order, Sink& sink) {
  const double v = el.volume * scale;
  double g[4][3], h[4][4];
#pragma GCC unroll 3
  for (int c = 0; c < 3; ++c) {
    g[1][c] = el.dm_inv(0, c);
    g[2][c] = el.dm_inv(1, c);
    g[3][c] = el.dm_inv(2, c);
    g[0][c] = -(g[1][c] + g[2][c] + g[3][c]);
  }
#pragma GCC unroll 4
  for (int a = 0; a < 4; ++a) {
#pragma GCC unroll 3
    for (int c = 0; c < 3; ++c) h[a][c] = r(c, 0) * g[a][0] + r(c, 1) * g[a][1] + r(c, 2) * g[a][2];
    h[a][3] = 0;
  }
  const double tr_s = s.trace();
  Mat3 m = -s;
  m.diagonal().array() += tr_s;
  const double det_m = m.determinant();
  // (tr S I - S) is singular only when two singular values sum to zero (flattened
  // element); there the rotation derivative is undefined and is left out.
  const double tr_abs = std::abs(tr_s) + 1e-300;
  const bool has_dr = std::abs(det_m) > 1e-12 * (tr_abs * tr_abs * tr_abs);
  const double coef = el.lambda * (tr_s - 3) - 2 * el.mu;
  Mat3 n = Mat3::Zero();
  if (has_dr) {
    const Mat3 w = (v * coef) * m.inverse();
    Mat3 rw;
    rw.noalias() = r * w;
    n.noalias() = rw * r.transpose();
  }
  // T_a = [h_a]x N.
  double t[4][3][3];
#pragma GCC unroll 4
  for (int a = 0; a < 4; ++a) {
    const double* ha = h[a];
#pragma GCC unroll 3
    for (int c = 0; c < 3; ++c) {
      t[a][0][c] = ha[1] * n(2, c) - ha[2] * n(1, c);
      t[a][1][c] = ha[2] * n(0, c) - ha[0] * n(2, c);
      t[a][2][c] = ha[0] * n(1, c) - ha[1] * n(0, c);
    }
  }
  const double lv = el.lambda * v, mv2 = 2 * el.mu * v;
#pragma GCC unroll 10
  for (int k = 0; k < 10; ++k) {
    const int a = order[kPairI[k]], b = order[kPairJ[k]];
    const double* hb = h[b];
    const double la[3] = {lv * h[a][0], lv * h[a][1], lv * h[a][2]};
    double out[9];
    // -T_a [h_b]x + lambda V h_a h_b^T
#pragma GCC unroll 3
    for (int q = 0; q < 3; ++q) {
      const double* tr = t[a][q];
      out[3 * q + 0] = (tr[2] * hb[1] - tr[1] * hb[2]) + la[q] * hb[0];
      out[3 * q + 1] = (tr[0] * hb[2] - tr[2] * hb[0]) + la[q] * hb[1];
      out[3 * q + 2] = (tr[1] * hb[0] - tr[0] * hb[1]) + la[q] * hb[2];
    }
    const double d = mv2 * (g[a][0] * g[b][0] + g[a][1] * g[b][1] + g[a][2] * g[b][2]);
    out[0] += d;
    out[4] += d;
    out[8] += d;
    sink.Block(k, out);
  }
}

// Writes an element's forces and blocks straight into f and the matrix.
struct DirectSink {
  const int* nodes;
  double* fp;
  const ElementScatter* scatter;
  BlockSparseMatrix* matrix;
  void Force(int a, const double* v) {
    double* f = fp + 3 * nodes[a];
    f[0] += v[0];
    f[1] += v[1];
    f[2] += v[2];
  }
  void ForceSub(int a, const double* v) {
    double* f = fp + 3 * nodes[a];
    f[0] -= v[0];
    f[1] -= v[1];
    f[2] -= v[2];
  }
  void Block(int k, const double* v) { Add9(matrix->block(scatter->slot[k]), v); }
};

}  // namespace

FemMethod ParseFemMethod(std::string_view name) {
  if (name == "small") return FemMethod::kSmall;
  if (name == "large") return FemMethod::kLarge;
  if (name == "polar") return FemMethod::kPolar;
  if (name == "svd") return FemMethod::kSvd;
  throw core::InputError(
      {}, core::StrCat("method = '", name, "' is not one of small, large, polar, svd"));
}

std::string_view FemMethodName(FemMethod method) {
  switch (method) {
    case FemMethod::kSmall:
      return "small";
    case FemMethod::kLarge:
      return "large";
    case FemMethod::kPolar:
      return "polar";
    case FemMethod::kSvd:
      return "svd";
  }
  return "?";
}

MaterialLaw ParseMaterialLaw(std::string_view name) {
  if (name == "corotated") return MaterialLaw::kCorotated;
  if (name == "stvenant_kirchhoff") return MaterialLaw::kStVenantKirchhoff;
  throw core::InputError(
      {}, core::StrCat("material = '", name, "' is not one of corotated, stvenant_kirchhoff"));
}

std::string_view MaterialLawName(MaterialLaw law) {
  return law == MaterialLaw::kStVenantKirchhoff ? "stvenant_kirchhoff" : "corotated";
}

Mat3 PolarRotation(const Mat3& f) {
  Mat3 x = f;
  for (int it = 0; it < 40; ++it) {
    const Mat3 x_inv = x.inverse();
    // Frobenius scaling: fast initial convergence; gamma -> 1 at convergence.
    const double gamma = std::sqrt(x_inv.norm() / x.norm());
    const Mat3 next = 0.5 * (gamma * x + x_inv.transpose() / gamma);
    const double change = (next - x).norm();
    x = next;
    if (change < 1e-14) break;
  }
  return x;
}

Mat3 PolarRotationWarm(const Mat3& f, const Mat3& guess) {
  // Newton on the rotation: with Y = Q^T F, the polar Q makes Y symmetric; linearising
  // Q <- Q exp([w]x) gives (tr(Ys) I - Ys) w = 2 axial(skew Y). Quadratic convergence from a
  // nearby guess (the previous step's rotation): two or three iterations per step. Once the
  // correction is below 1e-10 rad it is applied and the iteration stops (the next one would be
  // ~1e-20, below round-off).
  Mat3 q = guess;
  for (int it = 0; it < 8; ++it) {
    Mat3 y;
    y.noalias() = q.transpose() * f;
    const double r0 = y(2, 1) - y(1, 2), r1 = y(0, 2) - y(2, 0), r2 = y(1, 0) - y(0, 1);
    const double t = y(0, 0) + y(1, 1) + y(2, 2);
    // M = tr(Ys) I - Ys (symmetric) and its cofactors.
    const double m00 = t - y(0, 0), m11 = t - y(1, 1), m22 = t - y(2, 2);
    const double m01 = -0.5 * (y(0, 1) + y(1, 0)), m02 = -0.5 * (y(0, 2) + y(2, 0)),
                 m12 = -0.5 * (y(1, 2) + y(2, 1));
    const double c00 = m11 * m22 - m12 * m12, c01 = m02 * m12 - m01 * m22,
                 c02 = m01 * m12 - m02 * m11, c11 = m00 * m22 - m02 * m02,
                 c12 = m01 * m02 - m00 * m12, c22 = m00 * m11 - m01 * m01;
    const double det = m00 * c00 + m01 * c01 + m02 * c02;
    // Away from the solution M may be indefinite: use the robust iteration instead.
    if (!(det > 0) || !(m00 > 0)) break;
    const double inv = 1 / det;
    const double w0 = (c00 * r0 + c01 * r1 + c02 * r2) * inv;
    const double w1 = (c01 * r0 + c11 * r1 + c12 * r2) * inv;
    const double w2 = (c02 * r0 + c12 * r1 + c22 * r2) * inv;
    const double angle2 = w0 * w0 + w1 * w1 + w2 * w2;
    const double angle = std::sqrt(angle2);
    if (angle > 0.5) break;
    if (angle > 0) {
      // exp([w]x) = I + a [w]x + b [w]x^2 (Rodrigues), a = sin/angle, b = (1 - cos)/angle^2;
      // Taylor series below 1e-3 rad (their remainders are < 1e-19).
      double a, b;
      if (angle < 1e-3) {
        a = 1 - angle2 * (1.0 / 6 - angle2 / 120);
        b = 0.5 - angle2 * (1.0 / 24 - angle2 / 720);
      } else {
        a = std::sin(angle) / angle;
        b = (1 - std::cos(angle)) / angle2;
      }
      Mat3 e;
      e(0, 0) = 1 - b * (w1 * w1 + w2 * w2);
      e(1, 1) = 1 - b * (w0 * w0 + w2 * w2);
      e(2, 2) = 1 - b * (w0 * w0 + w1 * w1);
      e(0, 1) = b * w0 * w1 - a * w2;
      e(1, 0) = b * w0 * w1 + a * w2;
      e(0, 2) = b * w0 * w2 + a * w1;
      e(2, 0) = b * w0 * w2 - a * w1;
      e(1, 2) = b * w1 * w2 - a * w0;
      e(2, 1) = b * w1 * w2 + a * w0;
      const Mat3 q_old = q;
      q.noalias() = q_old * e;
    }
    if (angle < 1e-10) return q;
  }
  return PolarRotation(f);
}

Mat3 InvertibleRotation(const Mat3& f, bool* inverted) {
  Eigen::JacobiSVD<Mat3> svd(f, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 u = svd.matrixU();
  const Mat3& v = svd.matrixV();
  const bool flip = u.determinant() * v.determinant() < 0;
  if (flip) u.col(2) *= -1;  // smallest singular value changes sign: R stays a rotation
  if (inverted) *inverted = f.determinant() <= 0;
  return u * v.transpose();
}

TetrahedronFem::TetrahedronFem(const TetMesh& mesh, const TetFemParameters& p)
    : num_nodes_(static_cast<int>(mesh.points.size())), method_(p.method) {
  const core::SourceLocation here{};
  PLIANT_CHECK_INPUT(!mesh.tetrahedra.empty(), here,
                     "TetrahedronFEMForceField: mesh has no "
                     "tetrahedra");
  const size_t nt = mesh.tetrahedra.size();
  CheckMaterial(p, nt);
  rest_.resize(3 * num_nodes_);
  for (int i = 0; i < num_nodes_; ++i) rest_.segment<3>(3 * i) = mesh.points[i];
  elements_.resize(nt);
  for (size_t e = 0; e < nt; ++e) {
    const Tetra& t = mesh.tetrahedra[e];
    for (int a = 0; a < 4; ++a) {
      PLIANT_CHECK_INPUT(t[a] >= 0 && t[a] < num_nodes_, here, "tetrahedron ", e, ": node index ",
                         t[a], " out of range [0, ", num_nodes_, ")");
    }
    const Vec3& x0 = mesh.points[t[0]];
    Mat3 dm;
    dm << mesh.points[t[1]] - x0, mesh.points[t[2]] - x0, mesh.points[t[3]] - x0;
    const double det = dm.determinant();
    const double scale = std::max({dm.col(0).norm(), dm.col(1).norm(), dm.col(2).norm()});
    PLIANT_CHECK_INPUT(det > 1e-10 * scale * scale * scale, here, "tetrahedron ", e, " (nodes ",
                       t[0], " ", t[1], " ", t[2], " ", t[3], ") is ",
                       det < 0 ? "inverted" : "degenerate", ": signed volume = ", det / 6);
    TetElement& el = elements_[e];
    el.nodes = t;
    el.dm_inv = dm.inverse();
    el.volume = det / 6;
    if (!EdgeFrame(dm.col(0), dm.col(1), &el.rest_frame)) el.rest_frame.setIdentity();
  }
  if (method_ == FemMethod::kLarge) {
    large_.resize(nt);
    for (size_t e = 0; e < nt; ++e) {
      const TetElement& el = elements_[e];
      LargeElement& le = large_[e];
      const Vec3& x0 = mesh.points[el.nodes[0]];
      Mat3 dm;
      dm << mesh.points[el.nodes[1]] - x0, mesh.points[el.nodes[2]] - x0,
          mesh.points[el.nodes[3]] - x0;
      const Mat3 l0 = el.rest_frame * dm;  // upper triangular up to round-off
      const double l11 = l0(0, 0), l12 = l0(0, 1), l13 = l0(0, 2), l22 = l0(1, 1),
                   l23 = l0(1, 2), l33 = l0(2, 2);
      le.m[0] = 1 / l11;
      le.m[1] = -l12 / (l11 * l22);
      le.m[2] = (l12 * l23 - l13 * l22) / (l11 * l22 * l33);
      le.m[3] = 1 / l22;
      le.m[4] = -l23 / (l22 * l33);
      le.m[5] = 1 / l33;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) le.rest[3 * r + c] = el.rest_frame(r, c);
      le.volume = el.volume;
      le.nodes = el.nodes;
      le.order = SortedOrder(el.nodes);
    }
  }
  ApplyMaterial(p);
}

void TetrahedronFem::CheckMaterial(const TetFemParameters& p, std::size_t num_elements) {
  const core::SourceLocation here{};
  PLIANT_CHECK_INPUT(p.poisson_ratio > -1 && p.poisson_ratio < 0.5, here,
                     "TetrahedronFEMForceField: poissonRatio = ", p.poisson_ratio,
                     " must be in (-1, 0.5)");
  PLIANT_CHECK_INPUT(p.element_young_modulus.empty() ||
                         p.element_young_modulus.size() == num_elements,
                     here, "TetrahedronFEMForceField: youngModulus has ",
                     p.element_young_modulus.size(), " values, expected 1 or ", num_elements,
                     " (one per tetrahedron)");
  for (std::size_t e = 0; e < (p.element_young_modulus.empty() ? 1 : num_elements); ++e) {
    const double young =
        p.element_young_modulus.empty() ? p.young_modulus : p.element_young_modulus[e];
    PLIANT_CHECK_INPUT(young > 0 && std::isfinite(young), here,
                       "TetrahedronFEMForceField: youngModulus = ", young, " (tetrahedron ", e,
                       ") must be positive");
  }
}

void TetrahedronFem::ApplyMaterial(const TetFemParameters& p) {
  const double nu = p.poisson_ratio;
  for (std::size_t e = 0; e < elements_.size(); ++e) {
    TetElement& el = elements_[e];
    const double young =
        p.element_young_modulus.empty() ? p.young_modulus : p.element_young_modulus[e];
    std::tie(el.lambda, el.mu) = LameCoefficients(young, nu);
    if (method_ != FemMethod::kLarge) continue;
    LargeElement& le = large_[e];
    le.lambda_v = el.lambda * el.volume;
    le.mu_v = el.mu * el.volume;
    const Grad g = Gradients(el);
    for (int k = 0; k < 10; ++k)
      le.gg[k] = le.mu_v * g.col(le.order[kPairI[k]]).dot(g.col(le.order[kPairJ[k]]));
  }
}

void TetrahedronFem::SetMaterial(const TetFemParameters& p) {
  PLIANT_CHECK_INPUT(p.method == method_, core::SourceLocation{},
                     "TetrahedronFEMForceField: SetMaterial cannot change the method");
  CheckMaterial(p, elements_.size());
  ApplyMaterial(p);
}

// The large element in its frames (see LargeElement): returns 1 if inverted, 0 if not, -1
// (nothing written) when the current edges 01, 02 are degenerate and the general path must run.
template <bool kStiffness, class Sink>
[[gnu::always_inline]] inline int TetrahedronFem::LargeElementForce(
    const LargeElement& el, const double* xp, double scale, Mat3& rotation, Sink& sink,
    double& energy) {
  const double* p0 = xp + 3 * el.nodes[0];
  const double* p1 = xp + 3 * el.nodes[1];
  const double* p2 = xp + 3 * el.nodes[2];
  const double* p3 = xp + 3 * el.nodes[3];
  const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
  const double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
  const double e3[3] = {p3[0] - p0[0], p3[1] - p0[1], p3[2] - p0[2]};
  // Current frame R1 (rows ex, ey, ez), as EdgeFrame.
  const double z[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]};
  const double xn = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  const double zn = std::sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
  if (!(zn > 0) || !(xn > 0)) return -1;
  const double ixn = 1 / xn, izn = 1 / zn;
  const double ex[3] = {e1[0] * ixn, e1[1] * ixn, e1[2] * ixn};
  const double ez[3] = {z[0] * izn, z[1] * izn, z[2] * izn};
  const double ey[3] = {ez[1] * ex[2] - ez[2] * ex[1], ez[2] * ex[0] - ez[0] * ex[2],
                        ez[0] * ex[1] - ez[1] * ex[0]};
  // L = R1 D_s (upper triangular) and F0 = L L0^-1 (upper triangular, in the rest frame).
  const double l12 = ex[0] * e2[0] + ex[1] * e2[1] + ex[2] * e2[2];
  const double l22 = ey[0] * e2[0] + ey[1] * e2[1] + ey[2] * e2[2];
  const double l13 = ex[0] * e3[0] + ex[1] * e3[1] + ex[2] * e3[2];
  const double l23 = ey[0] * e3[0] + ey[1] * e3[1] + ey[2] * e3[2];
  const double l33 = ez[0] * e3[0] + ez[1] * e3[1] + ez[2] * e3[2];
  const double* m = el.m;
  const double f11 = xn * m[0], f12 = xn * m[1] + l12 * m[3];
  const double f13 = xn * m[2] + l12 * m[4] + l13 * m[5];
  const double f22 = l22 * m[3], f23 = l22 * m[4] + l23 * m[5], f33 = l33 * m[5];
  const bool inverted = !(f11 * f22 * f33 > 0);
  const double e11 = f11 - 1, e22 = f22 - 1, e33 = f33 - 1;
  const double e12 = 0.5 * f12, e13 = 0.5 * f13, e23 = 0.5 * f23;
  const double tr = e11 + e22 + e33;
  energy += el.mu_v * (e11 * e11 + e22 * e22 + e33 * e33 + 2 * (e12 * e12 + e13 * e13 + e23 * e23)) +
            0.5 * el.lambda_v * tr * tr;
  // -V sigma_0.
  const double mu2 = -2 * el.mu_v, ltr = -el.lambda_v * tr;
  const double s11 = mu2 * e11 + ltr, s22 = mu2 * e22 + ltr, s33 = mu2 * e33 + ltr;
  const double s12 = mu2 * e12, s13 = mu2 * e13, s23 = mu2 * e23;
  // t_a = -V sigma_0 (R0 g_a), R0 g_a the rows of L0^-1; f_a = R1^T t_a.
  const double t1[3] = {s11 * m[0] + s12 * m[1] + s13 * m[2], s12 * m[0] + s22 * m[1] + s23 * m[2],
                        s13 * m[0] + s23 * m[1] + s33 * m[2]};
  const double t2[3] = {s12 * m[3] + s13 * m[4], s22 * m[3] + s23 * m[4], s23 * m[3] + s33 * m[4]};
  const double t3[3] = {s13 * m[5], s23 * m[5], s33 * m[5]};
  double f1[3], f2[3], f3[3], f0[3];
#pragma GCC unroll 3
  for (int c = 0; c < 3; ++c) {
    f1[c] = t1[0] * ex[c] + t1[1] * ey[c] + t1[2] * ez[c];
    f2[c] = t2[0] * ex[c] + t2[1] * ey[c] + t2[2] * ez[c];
    f3[c] = t3[0] * ex[c] + t3[1] * ey[c] + t3[2] * ez[c];
    f0[c] = f1[c] + f2[c] + f3[c];
  }
  sink.Force(1, f1);
  sink.Force(2, f2);
  sink.Force(3, f3);
  sink.ForceSub(0, f0);
  // R = R1^T R0.
  const double* r0 = el.rest;
#pragma GCC unroll 3
  for (int c = 0; c < 3; ++c) {
    rotation(0, c) = ex[0] * r0[c] + ey[0] * r0[3 + c] + ez[0] * r0[6 + c];
    rotation(1, c) = ex[1] * r0[c] + ey[1] * r0[3 + c] + ez[1] * r0[6 + c];
    rotation(2, c) = ex[2] * r0[c] + ey[2] * r0[3 + c] + ez[2] * r0[6 + c];
  }
  if constexpr (kStiffness) {
    // h_a = R g_a = R1^T (R0 g_a); K_ab = lambda' h_a h_b^T + mu' h_b h_a^T + mu' g_a.g_b I.
    double h[4][4];  // padded: pairs (h1, h2) load in bounds
#pragma GCC unroll 3
    for (int c = 0; c < 3; ++c) {
      h[1][c] = m[0] * ex[c] + m[1] * ey[c] + m[2] * ez[c];
      h[2][c] = m[3] * ey[c] + m[4] * ez[c];
      h[3][c] = m[5] * ez[c];
      h[0][c] = -(h[1][c] + h[2][c] + h[3][c]);
    }
    h[0][3] = h[1][3] = h[2][3] = h[3][3] = 0;
    const double sl = scale * el.lambda_v, sm = scale * el.mu_v;
    const double* hs[4] = {h[el.order[0]], h[el.order[1]], h[el.order[2]], h[el.order[3]]};
    double la[4][4], ma[4][4];
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i) {
#pragma GCC unroll 4
      for (int c = 0; c < 4; ++c) {
        la[i][c] = sl * hs[i][c];
        ma[i][c] = sm * hs[i][c];
      }
    }
#pragma GCC unroll 10
    for (int k = 0; k < 10; ++k) {
      double v[9];
      LargeBlock(la[kPairI[k]], ma[kPairI[k]], hs[kPairJ[k]], scale * el.gg[k], v);
      sink.Block(k, v);
    }
  }
  return inverted;
}

namespace {
// One element of the force pass (and of the corotational stiffness when kStiffness): updates
// r (and stretch for polar/svd), adds its nodal forces to fp and its energy to energy.
template <bool kStiffness, class Sink>
inline bool ElementForceTo(const TetElement& el, FemMethod method, const double* xp, Mat3& r,
                           Mat3& stretch, double scale, Sink& sink, double& energy) {
  const ConstVec3Map x0(xp + 3 * el.nodes[0]);
  Mat3 ds;
  ds.col(0) = ConstVec3Map(xp + 3 * el.nodes[1]) - x0;
  ds.col(1) = ConstVec3Map(xp + 3 * el.nodes[2]) - x0;
  ds.col(2) = ConstVec3Map(xp + 3 * el.nodes[3]) - x0;
  const Mat3 F = ds * el.dm_inv;
  const double det_f = F.determinant();
  const bool inverted = !(det_f > 0);
  switch (method) {
    case FemMethod::kSmall:
      break;  // r stays identity
    case FemMethod::kLarge: {
      Mat3 frame;
      if (EdgeFrame(ds.col(0), ds.col(1), &frame)) r.noalias() = frame.transpose() * el.rest_frame;
      break;
    }
    case FemMethod::kPolar:
      // Warm start from the previous rotation (exact polar factor at convergence).
      r = inverted ? InvertibleRotation(F, nullptr) : PolarRotationWarm(F, r);
      break;
    case FemMethod::kSvd:
      r = InvertibleRotation(F, nullptr);
      break;
  }
  Mat3 rtf;
  rtf.noalias() = r.transpose() * F;
  Mat3 eps = 0.5 * (rtf + rtf.transpose());
  if (method == FemMethod::kPolar || method == FemMethod::kSvd) stretch = eps;
  eps.diagonal().array() -= 1.0;
  const double tr = eps.trace();
  energy += el.volume * (el.mu * eps.squaredNorm() + 0.5 * el.lambda * tr * tr);
  Mat3 sigma = (2 * el.mu) * eps;
  sigma.diagonal().array() += el.lambda * tr;
  Mat3 h;
  h.noalias() = (r * sigma) * el.dm_inv.transpose();
  h *= -el.volume;
  const Vec3 h0 = h.col(0) + h.col(1) + h.col(2);
  sink.Force(1, h.col(0).data());
  sink.Force(2, h.col(1).data());
  sink.Force(3, h.col(2).data());
  sink.ForceSub(0, h0.data());
  if constexpr (kStiffness) CorotationalBlocks(el, r, scale, sink.scatter->order, sink);
  return inverted;
}

// For an element touching nodes that another thread's elements touch too: its contributions
// to those nodes (and to blocks between two such nodes) are kept in `buffer` (12 force values,
// then 9 per block pair k), added afterwards in element order; the others go straight in.
struct SplitSink {
  const int* nodes;
  double* fp;
  const ElementScatter* scatter;
  BlockSparseMatrix* matrix;
  unsigned shared;  // bit a: node a shared; bit 4 + k: block pair k shared
  double* buffer;
  void Force(int a, const double* v) {
    if (shared >> a & 1u) {
      std::copy_n(v, 3, buffer + 3 * a);
    } else {
      double* f = fp + 3 * nodes[a];
      f[0] += v[0];
      f[1] += v[1];
      f[2] += v[2];
    }
  }
  void ForceSub(int a, const double* v) {  // node 0; the sign is applied when flushing
    if (shared >> a & 1u) {
      std::copy_n(v, 3, buffer + 3 * a);
    } else {
      double* f = fp + 3 * nodes[a];
      f[0] -= v[0];
      f[1] -= v[1];
      f[2] -= v[2];
    }
  }
  void Block(int k, const double* v) {
    if (shared >> (4 + k) & 1u) {
      std::copy_n(v, 9, buffer + 12 + 9 * k);
    } else {
      double* b = matrix->block(scatter->slot[k]);
      for (int i = 0; i < 9; ++i) b[i] += v[i];
    }
  }
};
constexpr int kSplitBuffer = 12 + 9 * 10;

}  // namespace

TetFemData TetrahedronFem::MakeData() const {
  TetFemData d;
  d.rotation.assign(elements_.size(), Mat3::Identity());
  d.stretch.assign(elements_.size(), Mat3::Identity());
  d.inverted.assign(elements_.size(), 0);
  return d;
}

template <bool kStiffness>
void TetrahedronFem::ForceLoop(const Eigen::VectorXd& x, TetFemData& data, Eigen::VectorXd& f,
                               double scale, const ElementScatter* slots,
                               BlockSparseMatrix* matrix) const {
  PLIANT_ASSERT(x.size() == 3 * num_nodes_ && f.size() == 3 * num_nodes_);
  PLIANT_ASSERT(data.rotation.size() == elements_.size());
  const double* xp = x.data();
  double* fp = f.data();
  int num_inverted = 0;
  double energy = 0;
  const int ne = num_elements();
  for (int e = 0; e < ne; ++e) {
    const TetElement& el = elements_[e];
    int inverted = -1;
    if (method_ == FemMethod::kLarge) {
      DirectSink sink{large_[e].nodes.data(), fp, kStiffness ? slots + e : nullptr, matrix};
      inverted = LargeElementForce<kStiffness>(large_[e], xp, scale, data.rotation[e], sink,
                                               energy);
    }
    if (inverted < 0) {
      DirectSink sink{el.nodes.data(), fp, kStiffness ? slots + e : nullptr, matrix};
      inverted = ElementForceTo<kStiffness>(el, method_, xp, data.rotation[e], data.stretch[e],
                                            scale, sink, energy);
    }
    num_inverted += inverted;
    data.inverted[e] = inverted;
  }
  data.num_inverted = num_inverted;
  data.energy = energy;
}

template <bool kStiffness>
void TetrahedronFem::ForceLoopParallel(const Eigen::VectorXd& x, TetFemData& data,
                                       Eigen::VectorXd& f, double scale,
                                       const ElementScatter* slots, BlockSparseMatrix* matrix,
                                       ThreadPool& pool, ElementSchedule& schedule) const {
  PLIANT_ASSERT(x.size() == 3 * num_nodes_ && f.size() == 3 * num_nodes_);
  PLIANT_ASSERT(data.rotation.size() == elements_.size());
  PLIANT_ASSERT(schedule.num_threads() == pool.size());
  const double* xp = x.data();
  double* fp = f.data();
  double* energy = schedule.energy.data();
  // Each thread runs its elements in ascending order. A node (block) touched by one thread only
  // receives its sums in the serial order; the shared ones are buffered and added below in
  // element order, so the result is the serial one exactly.
  auto element = [&](int e, auto& sink, double& term) {
    int inverted = -1;
    if (method_ == FemMethod::kLarge)
      inverted = LargeElementForce<kStiffness>(large_[e], xp, scale, data.rotation[e], sink, term);
    if (inverted < 0)
      inverted = ElementForceTo<kStiffness>(elements_[e], method_, xp, data.rotation[e],
                                            data.stretch[e], scale, sink, term);
    return inverted;
  };
  double* values = kStiffness ? matrix->values().data() : nullptr;
  // Zeroes the runs [first, last) of list (pairs of offsets into data, scaled by width).
  auto zero = [](const std::vector<int>& runs, const std::vector<int>& start, int which,
                 double* data, size_t width) {
    for (int r = start[which]; r < start[which + 1]; r += 2)
      std::fill(data + width * runs[r], data + width * runs[r + 1], 0.0);
  };
  const int num_threads = pool.size();
  pool.Run([&](int t) {
    zero(schedule.dof_runs, schedule.dof_start, t, fp, 1);
    if constexpr (kStiffness) zero(schedule.block_runs, schedule.block_start, t, values, 9);
    int inverted_count = 0;
    for (int i = schedule.range[t]; i < schedule.range[t + 1]; ++i) {
      const int e = schedule.elements[i];
      const int split = schedule.split_index[e];
      const int* nodes = elements_[e].nodes.data();
      const ElementScatter* scatter = kStiffness ? slots + e : nullptr;
      double term = 0;
      int inverted;
      if (split < 0) {
        DirectSink sink{nodes, fp, scatter, matrix};
        inverted = element(e, sink, term);
      } else {
        SplitSink sink{nodes,
                       fp,
                       scatter,
                       matrix,
                       schedule.shared[split],
                       schedule.buffer.data() + kSplitBuffer * static_cast<size_t>(split)};
        inverted = element(e, sink, term);
      }
      energy[e] = term;
      inverted_count += inverted;
      data.inverted[e] = inverted;
    }
    schedule.inverted[t] = inverted_count;
    pool.Sync();
    // The buffered terms, in element order, in the same fork-join: thread 0 the forces (and the
    // energy sum), thread 1 the blocks (other data: the two run side by side).
    if (t == 0) {
      zero(schedule.dof_runs, schedule.dof_start, num_threads, fp, 1);
      for (size_t i = 0; i < schedule.split.size(); ++i) {
        const int* nodes = elements_[schedule.split[i]].nodes.data();
        const unsigned shared = schedule.shared[i];
        const double* buf = schedule.buffer.data() + kSplitBuffer * i;
        if (shared & 1u) Vec3Map(fp + 3 * nodes[0]) -= ConstVec3Map(buf);
        for (int a = 1; a < 4; ++a)
          if (shared >> a & 1u) Vec3Map(fp + 3 * nodes[a]) += ConstVec3Map(buf + 3 * a);
      }
      double total = 0;
      int num_inverted = 0;
      for (int e = 0; e < num_elements(); ++e) total += energy[e];
      for (int u = 0; u < pool.size(); ++u) num_inverted += schedule.inverted[u];
      data.num_inverted = num_inverted;
      data.energy = total;
    } else if (t == 1 && kStiffness) {
      zero(schedule.block_runs, schedule.block_start, num_threads, values, 9);
      for (size_t i = 0; i < schedule.split.size(); ++i) {
        const unsigned shared = schedule.shared[i];
        if (!(shared >> 4)) continue;
        const double* buf = schedule.buffer.data() + kSplitBuffer * i + 12;
        const ElementScatter& scatter = slots[schedule.split[i]];
        for (int k = 0; k < 10; ++k) {
          if (!(shared >> (4 + k) & 1u)) continue;
          double* blk = matrix->block(scatter.slot[k]);
          for (int q = 0; q < 9; ++q) blk[q] += buf[9 * k + q];
        }
      }
    }
  });
}

namespace {
// The cut near `target` (within `window`) of the element sequence `order` that the fewest
// nodes straddle (touched by elements on both sides); ties go to the cut nearest the target.
int BestCut(const std::vector<int>& straddle_diff, int target, int window, int lo, int hi) {
  int best = std::clamp(target, lo, hi), best_count = std::numeric_limits<int>::max();
  int count = 0;
  for (int c = 0; c <= hi; ++c) {
    count += straddle_diff[c];
    if (c < lo || c < target - window || c > target + window) continue;
    if (count < best_count ||
        (count == best_count && std::abs(c - target) < std::abs(best - target))) {
      best = c;
      best_count = count;
    }
  }
  return best;
}
}  // namespace

ElementSchedule TetrahedronFem::MakeElementSchedule(int num_threads,
                                                    std::span<const ElementScatter> slots,
                                                    int num_blocks) const {
  PLIANT_ASSERT(num_threads >= 1 && slots.size() == elements_.size());
  const int ne = num_elements();
  // Candidate element sequences: the element order itself, and the elements sorted by their
  // rest centroid along x, y or z (slabs). Each is cut into num_threads parts near equal sizes
  // where few nodes straddle the cut; the one with the fewest split elements is kept (on the
  // cantilever, slabs across the long axis: 8 % of the elements split instead of 30 %).
  auto partition = [&](const std::vector<int>& order) {
    std::vector<int> first(num_nodes_, ne), last(num_nodes_, -1);
    for (int i = 0; i < ne; ++i)
      for (int n : elements_[order[i]].nodes) {
        first[n] = std::min(first[n], i);
        last[n] = std::max(last[n], i);
      }
    // Node n straddles the cuts c in (first[n], last[n]].
    std::vector<int> diff(ne + 2, 0);
    for (int n = 0; n < num_nodes_; ++n)
      if (last[n] > first[n]) {
        ++diff[first[n] + 1];
        --diff[last[n] + 1];
      }
    std::vector<int> cut(num_threads + 1, 0);
    cut[num_threads] = ne;
    const int window = std::max(1, ne / (25 * num_threads));  // +-4 % of a part
    for (int t = 1; t < num_threads; ++t)
      cut[t] = BestCut(diff, static_cast<int>(static_cast<long>(ne) * t / num_threads), window,
                       cut[t - 1], ne);
    ElementSchedule s;
    s.range = cut;
    s.elements = order;
    for (int t = 0; t < num_threads; ++t)
      std::sort(s.elements.begin() + cut[t], s.elements.begin() + cut[t + 1]);
    return s;
  };
  auto count_split = [&](ElementSchedule& s) {
    // Owner of each node: the only thread touching it, or -2 when shared.
    std::vector<int> owner(num_nodes_, -1);
    for (int t = 0; t < num_threads; ++t)
      for (int i = s.range[t]; i < s.range[t + 1]; ++i)
        for (int n : elements_[s.elements[i]].nodes)
          owner[n] = (owner[n] == -1 || owner[n] == t) ? t : -2;
    s.split_index.assign(ne, -1);
    s.split.clear();
    s.shared.clear();
    for (int e = 0; e < ne; ++e) {
      unsigned shared = 0;
      for (int a = 0; a < 4; ++a)
        if (owner[elements_[e].nodes[a]] == -2) shared |= 1u << a;
      if (shared == 0) continue;
      const std::array<unsigned char, 4> order = SortedOrder(elements_[e].nodes);
      for (int k = 0; k < 10; ++k)
        if ((shared >> order[kPairI[k]] & 1u) && (shared >> order[kPairJ[k]] & 1u))
          shared |= 1u << (4 + k);
      s.split_index[e] = static_cast<int>(s.split.size());
      s.split.push_back(e);
      s.shared.push_back(shared);
    }
    return s.split.size();
  };
  std::vector<int> order(ne);
  for (int e = 0; e < ne; ++e) order[e] = e;
  ElementSchedule best = partition(order);
  size_t best_split = count_split(best);
  for (int axis = 0; axis < 3 && num_threads > 1; ++axis) {
    std::vector<double> key(ne);
    for (int e = 0; e < ne; ++e) {
      double sum = 0;
      for (int n : elements_[e].nodes) sum += rest_[3 * n + axis];
      key[e] = sum;
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
    ElementSchedule s = partition(order);
    const size_t split = count_split(s);
    if (split < best_split) {
      best = std::move(s);
      best_split = split;
    }
  }
  // Who zeroes what: the one thread writing an entry, thread 0 for the entries no element
  // touches, num_threads (the flush) for the shared ones.
  auto runs = [&](const std::vector<int>& owner, std::vector<int>& list, std::vector<int>& start) {
    list.clear();
    start.assign(num_threads + 2, 0);
    for (int w = 0; w <= num_threads; ++w) {
      start[w] = static_cast<int>(list.size());
      for (int i = 0; i < static_cast<int>(owner.size()); ++i) {
        const int o = owner[i] == -1 ? 0 : owner[i] == -2 ? num_threads : owner[i];
        if (o != w) continue;
        if (!list.empty() && static_cast<int>(list.size()) > start[w] && list.back() == i) {
          list.back() = i + 1;
        } else {
          list.push_back(i);
          list.push_back(i + 1);
        }
      }
    }
    start[num_threads + 1] = static_cast<int>(list.size());
  };
  std::vector<int> node_owner(num_nodes_, -1), block_owner(num_blocks, -1);
  for (int t = 0; t < num_threads; ++t)
    for (int i = best.range[t]; i < best.range[t + 1]; ++i) {
      const int e = best.elements[i];
      for (int n : elements_[e].nodes)
        node_owner[n] = (node_owner[n] == -1 || node_owner[n] == t) ? t : -2;
      const unsigned shared = best.split_index[e] < 0 ? 0u : best.shared[best.split_index[e]];
      for (int k = 0; k < 10; ++k) {
        PLIANT_ASSERT(slots[e].slot[k] >= 0 && slots[e].slot[k] < num_blocks);
        int& owner = block_owner[slots[e].slot[k]];
        const int writer = (shared >> (4 + k) & 1u) ? -2 : t;
        PLIANT_ASSERT(owner == -1 || owner == writer, "a block written directly and buffered");
        owner = writer;
      }
    }
  std::vector<int> dof_owner(3 * static_cast<size_t>(num_nodes_));
  for (int n = 0; n < num_nodes_; ++n)
    for (int c = 0; c < 3; ++c) dof_owner[3 * n + c] = node_owner[n];
  runs(dof_owner, best.dof_runs, best.dof_start);
  runs(block_owner, best.block_runs, best.block_start);
  best.buffer.assign(kSplitBuffer * best.split.size(), 0.0);
  best.energy.assign(ne, 0.0);
  best.inverted.assign(num_threads, 0);
  return best;
}

void TetrahedronFem::AddForce(const Eigen::VectorXd& x, TetFemData& data,
                              Eigen::VectorXd& f) const {
  ForceLoop<false>(x, data, f, 0.0, nullptr, nullptr);
}

void TetrahedronFem::AddForceAndStiffness(const Eigen::VectorXd& x, TetFemData& data,
                                          Eigen::VectorXd& f, double scale,
                                          std::span<const ElementScatter> slots,
                                          BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(slots.size() == elements_.size());
  ForceLoop<true>(x, data, f, scale, slots.data(), &matrix);
}

void TetrahedronFem::SetForceAndStiffness(const Eigen::VectorXd& x, TetFemData& data,
                                          Eigen::VectorXd& f, double scale,
                                          std::span<const ElementScatter> slots,
                                          BlockSparseMatrix& matrix, ThreadPool* pool,
                                          ElementSchedule* schedule) const {
  if (pool == nullptr || pool->size() == 1 || schedule == nullptr) {
    f.setZero();
    matrix.SetZero();
    AddForceAndStiffness(x, data, f, scale, slots, matrix);
    return;
  }
  PLIANT_ASSERT(slots.size() == elements_.size());
  PLIANT_ASSERT(schedule->block_start.size() == static_cast<size_t>(pool->size()) + 2);
  ForceLoopParallel<true>(x, data, f, scale, slots.data(), &matrix, *pool, *schedule);
}

std::vector<ElementScatter> TetrahedronFem::ElementSlots(const BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(matrix.num_block_rows() == num_nodes_);
  std::vector<ElementScatter> slots(elements_.size());
  for (size_t e = 0; e < elements_.size(); ++e) {
    const std::array<int, 4>& nodes = elements_[e].nodes;
    ElementScatter& s = slots[e];
    s.order = SortedOrder(nodes);
    for (int k = 0; k < 10; ++k) {
      s.slot[k] = matrix.BlockIndex(nodes[s.order[kPairI[k]]], nodes[s.order[kPairJ[k]]]);
      PLIANT_ASSERT(s.slot[k] >= 0, "matrix pattern lacks an element block");
    }
  }
  return slots;
}

void TetrahedronFem::AddStiffness(const TetFemData& data, TangentKind kind, double scale,
                                  std::span<const ElementScatter> slots,
                                  BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(slots.size() == elements_.size());
  const bool exact =
      kind == TangentKind::kExact && (method_ == FemMethod::kPolar || method_ == FemMethod::kSvd);
  const int ne = num_elements();
  for (int e = 0; e < ne; ++e) {
    const TetElement& el = elements_[e];
    const Mat3& r = data.rotation[e];
    const ElementScatter& scatter = slots[e];
    DirectSink sink{el.nodes.data(), nullptr, &scatter, &matrix};
    if (!exact) {
      CorotationalBlocks(el, r, scale, scatter.order, sink);
      continue;
    }
    ExactBlocks(el, r, data.stretch[e], scale, scatter.order, sink);
  }
}

void TetrahedronFem::AddStiffnessProduct(const TetFemData& data, double scale,
                                         const Eigen::VectorXd& dx, Eigen::VectorXd& out) const {
  PLIANT_ASSERT(dx.size() == 3 * num_nodes_ && out.size() == 3 * num_nodes_);
  const double* xp = dx.data();
  double* op = out.data();
  const int ne = num_elements();
  for (int e = 0; e < ne; ++e) {
    const TetElement& el = elements_[e];
    const Mat3& r = data.rotation[e];
    const ConstVec3Map u0(xp + 3 * el.nodes[0]);
    Mat3 ds;
    ds.col(0) = ConstVec3Map(xp + 3 * el.nodes[1]) - u0;
    ds.col(1) = ConstVec3Map(xp + 3 * el.nodes[2]) - u0;
    ds.col(2) = ConstVec3Map(xp + 3 * el.nodes[3]) - u0;
    Mat3 rtdf;
    rtdf.noalias() = r.transpose() * (ds * el.dm_inv);
    const Mat3 eps = 0.5 * (rtdf + rtdf.transpose());
    Mat3 sigma = (2 * el.mu) * eps;
    sigma.diagonal().array() += el.lambda * eps.trace();
    Mat3 h;
    h.noalias() = (r * sigma) * el.dm_inv.transpose();
    h *= el.volume * scale;
    Vec3Map(op + 3 * el.nodes[1]) += h.col(0);
    Vec3Map(op + 3 * el.nodes[2]) += h.col(1);
    Vec3Map(op + 3 * el.nodes[3]) += h.col(2);
    Vec3Map(op + 3 * el.nodes[0]) -= h.col(0) + h.col(1) + h.col(2);
  }
}

double TetrahedronFem::Energy(const Eigen::VectorXd& x) const {
  if (method_ == FemMethod::kLarge) return std::numeric_limits<double>::quiet_NaN();
  double energy = 0;
  for (const TetElement& el : elements_) {
    const Vec3 x0 = x.segment<3>(3 * el.nodes[0]);
    Mat3 ds;
    ds << x.segment<3>(3 * el.nodes[1]) - x0, x.segment<3>(3 * el.nodes[2]) - x0,
        x.segment<3>(3 * el.nodes[3]) - x0;
    const Mat3 F = ds * el.dm_inv;
    Mat3 r = Mat3::Identity();
    if (method_ == FemMethod::kPolar)
      r = F.determinant() > 0 ? PolarRotation(F) : InvertibleRotation(F, nullptr);
    if (method_ == FemMethod::kSvd) r = InvertibleRotation(F, nullptr);
    const Mat3 rtf = r.transpose() * F;
    Mat3 eps = 0.5 * (rtf + rtf.transpose()) - Mat3::Identity();
    energy += el.volume * (el.mu * eps.squaredNorm() + 0.5 * el.lambda * eps.trace() * eps.trace());
  }
  return energy;
}

}  // namespace pliant::fem

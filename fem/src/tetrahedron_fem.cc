#include "pliant/fem/tetrahedron_fem.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "pliant/core/error.h"
#include "pliant/fem/thread_pool.h"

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

inline void AddBlock(double* b, const Mat3& k) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) b[3 * r + c] += k(r, c);
}

// Adds the element block K_ab (a <= b locally) to the stored upper triangle: slot >= 0 is the
// block (n_a, n_b) itself, ~slot the block (n_b, n_a) that holds its transpose.
inline void AddElementBlock(BlockSparseMatrix& m, int slot, const Mat3& k) {
  if (slot >= 0) {
    AddBlock(m.block(slot), k);
  } else {
    double* b = m.block(~slot);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) b[3 * r + c] += k(c, r);
  }
}

// K_ab = V (lambda h_a h_b^T + mu h_b h_a^T + mu (g_a . g_b) I), h = R g, passed as
// sink.Block(4 a + b, K_ab) for a <= b.
template <class Sink>
inline void CorotationalBlocks(const TetElement& el, const Mat3& r, double scale, Sink& sink) {
  const Grad g = Gradients(el);
  Grad hh;
  hh.noalias() = r * g;
  const double vl = scale * el.volume * el.lambda, vm = scale * el.volume * el.mu;
  for (int a = 0; a < 4; ++a) {
    const Vec3 la = vl * hh.col(a), ma = vm * hh.col(a);
    for (int b = a; b < 4; ++b) {
      Mat3 k = la * hh.col(b).transpose() + hh.col(b) * ma.transpose();
      k.diagonal().array() += vm * g.col(a).dot(g.col(b));
      sink.Block(4 * a + b, k);
    }
  }
}

// Writes an element's forces and blocks straight into f and the matrix.
struct DirectSink {
  const TetElement& el;
  double* fp;
  const std::array<int, 16>* slot;
  BlockSparseMatrix* matrix;
  void Force(int a, const Vec3& v) { Vec3Map(fp + 3 * el.nodes[a]) += v; }
  void ForceSub(int a, const Vec3& v) { Vec3Map(fp + 3 * el.nodes[a]) -= v; }
  void Block(int ab, const Mat3& k) { AddElementBlock(*matrix, (*slot)[ab], k); }
};

inline void AddCorotationalBlocks(const TetElement& el, const Mat3& r, double scale,
                                  const std::array<int, 16>& slot, BlockSparseMatrix& matrix) {
  DirectSink sink{el, nullptr, &slot, &matrix};
  CorotationalBlocks(el, r, scale, sink);
}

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
  // nearby guess (the previous step's rotation): one or two iterations per step.
  Mat3 q = guess;
  for (int it = 0; it < 8; ++it) {
    const Mat3 y = q.transpose() * f;
    const Vec3 rhs(y(2, 1) - y(1, 2), y(0, 2) - y(2, 0), y(1, 0) - y(0, 1));
    Mat3 m = -0.5 * (y + y.transpose());
    m.diagonal().array() += y.trace();
    // Away from the solution M may be indefinite: use the robust iteration instead.
    if (!(m.determinant() > 0) || !(m(0, 0) > 0)) break;
    const Vec3 w = m.inverse() * rhs;
    const double angle = w.norm();
    if (angle > 0.5) break;
    if (angle > 0) q = q * Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
    if (angle < 1e-13) return q;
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
  PLIANT_CHECK_INPUT(p.poisson_ratio > -1 && p.poisson_ratio < 0.5, here,
                     "TetrahedronFEMForceField: poissonRatio = ", p.poisson_ratio,
                     " must be in (-1, 0.5)");
  PLIANT_CHECK_INPUT(!mesh.tetrahedra.empty(), here,
                     "TetrahedronFEMForceField: mesh has no "
                     "tetrahedra");
  const size_t nt = mesh.tetrahedra.size();
  PLIANT_CHECK_INPUT(p.element_young_modulus.empty() || p.element_young_modulus.size() == nt, here,
                     "TetrahedronFEMForceField: youngModulus has ", p.element_young_modulus.size(),
                     " values, expected 1 or ", nt, " (one per tetrahedron)");
  rest_.resize(3 * num_nodes_);
  for (int i = 0; i < num_nodes_; ++i) rest_.segment<3>(3 * i) = mesh.points[i];
  elements_.resize(nt);
  const double nu = p.poisson_ratio;
  for (size_t e = 0; e < nt; ++e) {
    const Tetra& t = mesh.tetrahedra[e];
    for (int a = 0; a < 4; ++a) {
      PLIANT_CHECK_INPUT(t[a] >= 0 && t[a] < num_nodes_, here, "tetrahedron ", e, ": node index ",
                         t[a], " out of range [0, ", num_nodes_, ")");
    }
    const double young =
        p.element_young_modulus.empty() ? p.young_modulus : p.element_young_modulus[e];
    PLIANT_CHECK_INPUT(young > 0 && std::isfinite(young), here,
                       "TetrahedronFEMForceField: youngModulus = ", young, " (tetrahedron ", e,
                       ") must be positive");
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
    el.lambda = young * nu / ((1 + nu) * (1 - 2 * nu));
    el.mu = young / (2 * (1 + nu));
    if (!EdgeFrame(dm.col(0), dm.col(1), &el.rest_frame)) el.rest_frame.setIdentity();
  }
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
        if (EdgeFrame(ds.col(0), ds.col(1), &frame))
          r.noalias() = frame.transpose() * el.rest_frame;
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
    sink.Force(1, h.col(0));
    sink.Force(2, h.col(1));
    sink.Force(3, h.col(2));
    sink.ForceSub(0, Vec3(h.col(0) + h.col(1) + h.col(2)));
    if constexpr (kStiffness) CorotationalBlocks(el, r, scale, sink);
    return inverted;
}

template <bool kStiffness>
inline bool ElementForce(const TetElement& el, FemMethod method, const double* xp, Mat3& r,
                         Mat3& stretch, double* fp, double scale, const std::array<int, 16>* slot,
                         BlockSparseMatrix* matrix, double& energy) {
  DirectSink sink{el, fp, slot, matrix};
  return ElementForceTo<kStiffness>(el, method, xp, r, stretch, scale, sink, energy);
}

// For an element touching nodes that another thread's elements touch too: its contributions
// to those nodes (and to blocks between two such nodes) are kept in `buffer` (12 force values,
// then 9 per block 4 a + b), added afterwards in element order; the others go straight in.
struct SplitSink {
  const TetElement& el;
  double* fp;
  const std::array<int, 16>* slot;
  BlockSparseMatrix* matrix;
  unsigned shared;  // bit a: node a shared; bit 4 + ab: block ab shared
  double* buffer;
  void Force(int a, const Vec3& v) {
    if (shared >> a & 1u) {
      Vec3Map(buffer + 3 * a) = v;
    } else {
      Vec3Map(fp + 3 * el.nodes[a]) += v;
    }
  }
  void ForceSub(int a, const Vec3& v) {  // node 0; the sign is applied when flushing
    if (shared >> a & 1u) {
      Vec3Map(buffer + 3 * a) = v;
    } else {
      Vec3Map(fp + 3 * el.nodes[a]) -= v;
    }
  }
  void Block(int ab, const Mat3& k) {
    if (shared >> (4 + ab) & 1u) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(buffer + 12 + 9 * ab) = k;
    } else {
      AddElementBlock(*matrix, (*slot)[ab], k);
    }
  }
};
constexpr int kSplitBuffer = 12 + 9 * 16;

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
                               double scale, const std::array<int, 16>* slots,
                               BlockSparseMatrix* matrix) const {
  PLIANT_ASSERT(x.size() == 3 * num_nodes_ && f.size() == 3 * num_nodes_);
  PLIANT_ASSERT(data.rotation.size() == elements_.size());
  const double* xp = x.data();
  double* fp = f.data();
  int num_inverted = 0;
  double energy = 0;
  const int ne = num_elements();
  for (int e = 0; e < ne; ++e) {
    const bool inverted = ElementForce<kStiffness>(elements_[e], method_, xp, data.rotation[e],
                                                   data.stretch[e], fp, scale,
                                                   kStiffness ? slots + e : nullptr, matrix, energy);
    num_inverted += inverted;
    data.inverted[e] = inverted;
  }
  data.num_inverted = num_inverted;
  data.energy = energy;
}

template <bool kStiffness>
void TetrahedronFem::ForceLoopParallel(const Eigen::VectorXd& x, TetFemData& data,
                                       Eigen::VectorXd& f, double scale,
                                       const std::array<int, 16>* slots,
                                       BlockSparseMatrix* matrix, ThreadPool& pool,
                                       ElementSchedule& schedule) const {
  PLIANT_ASSERT(x.size() == 3 * num_nodes_ && f.size() == 3 * num_nodes_);
  PLIANT_ASSERT(data.rotation.size() == elements_.size());
  PLIANT_ASSERT(schedule.num_threads() == pool.size());
  const double* xp = x.data();
  double* fp = f.data();
  double* energy = schedule.energy.data();
  // Each thread runs its element range in order. A node (block) touched by one range only
  // receives its sums in the serial order; the shared ones are buffered and added below in
  // element order, so the result is the serial one exactly.
  pool.Run([&](int t) {
    int inverted_count = 0;
    for (int e = schedule.range[t]; e < schedule.range[t + 1]; ++e) {
      const TetElement& el = elements_[e];
      const int split = schedule.split_index[e];
      double term = 0;
      bool inverted;
      if (split < 0) {
        DirectSink sink{el, fp, kStiffness ? slots + e : nullptr, matrix};
        inverted = ElementForceTo<kStiffness>(el, method_, xp, data.rotation[e], data.stretch[e],
                                              scale, sink, term);
      } else {
        SplitSink sink{el,
                       fp,
                       kStiffness ? slots + e : nullptr,
                       matrix,
                       schedule.shared[split],
                       schedule.buffer.data() + kSplitBuffer * static_cast<size_t>(split)};
        inverted = ElementForceTo<kStiffness>(el, method_, xp, data.rotation[e], data.stretch[e],
                                              scale, sink, term);
      }
      energy[e] = term;
      inverted_count += inverted;
      data.inverted[e] = inverted;
    }
    schedule.inverted[t] = inverted_count;
  });
  for (size_t i = 0; i < schedule.split.size(); ++i) {
    const int e = schedule.split[i];
    const TetElement& el = elements_[e];
    const unsigned shared = schedule.shared[i];
    const double* buf = schedule.buffer.data() + kSplitBuffer * i;
    if (shared & 1u) Vec3Map(fp + 3 * el.nodes[0]) -= ConstVec3Map(buf);
    for (int a = 1; a < 4; ++a)
      if (shared >> a & 1u) Vec3Map(fp + 3 * el.nodes[a]) += ConstVec3Map(buf + 3 * a);
    if constexpr (kStiffness) {
      for (int ab = 0; ab < 16; ++ab) {
        if (!(shared >> (4 + ab) & 1u)) continue;
        const Mat3 k = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
            buf + 12 + 9 * ab);
        AddElementBlock(*matrix, slots[e][ab], k);
      }
    }
  }
  double total = 0;
  int num_inverted = 0;
  for (int e = 0; e < num_elements(); ++e) total += energy[e];
  for (int t = 0; t < pool.size(); ++t) num_inverted += schedule.inverted[t];
  data.num_inverted = num_inverted;
  data.energy = total;
}

ElementSchedule TetrahedronFem::MakeElementSchedule(int num_threads) const {
  PLIANT_ASSERT(num_threads >= 1);
  ElementSchedule s;
  const int ne = num_elements();
  s.range.resize(num_threads + 1);
  for (int t = 0; t <= num_threads; ++t)
    s.range[t] = static_cast<int>(static_cast<long>(ne) * t / num_threads);
  // Owner of each node: the only range touching it, or -2 when shared.
  std::vector<int> owner(num_nodes_, -1);
  for (int t = 0; t < num_threads; ++t)
    for (int e = s.range[t]; e < s.range[t + 1]; ++e)
      for (int n : elements_[e].nodes) owner[n] = (owner[n] == -1 || owner[n] == t) ? t : -2;
  s.split_index.assign(ne, -1);
  for (int e = 0; e < ne; ++e) {
    unsigned shared = 0;
    for (int a = 0; a < 4; ++a)
      if (owner[elements_[e].nodes[a]] == -2) shared |= 1u << a;
    if (shared == 0) continue;
    for (int a = 0; a < 4; ++a)
      for (int b = a; b < 4; ++b)
        if ((shared >> a & 1u) && (shared >> b & 1u)) shared |= 1u << (4 + 4 * a + b);
    s.split_index[e] = static_cast<int>(s.split.size());
    s.split.push_back(e);
    s.shared.push_back(shared);
  }
  s.buffer.assign(kSplitBuffer * s.split.size(), 0.0);
  s.energy.assign(ne, 0.0);
  s.inverted.assign(num_threads, 0);
  return s;
}

void TetrahedronFem::AddForce(const Eigen::VectorXd& x, TetFemData& data,
                              Eigen::VectorXd& f) const {
  ForceLoop<false>(x, data, f, 0.0, nullptr, nullptr);
}

void TetrahedronFem::AddForceAndStiffness(const Eigen::VectorXd& x, TetFemData& data,
                                          Eigen::VectorXd& f, double scale,
                                          std::span<const std::array<int, 16>> slots,
                                          BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(slots.size() == elements_.size());
  ForceLoop<true>(x, data, f, scale, slots.data(), &matrix);
}

void TetrahedronFem::AddForceAndStiffness(const Eigen::VectorXd& x, TetFemData& data,
                                          Eigen::VectorXd& f, double scale,
                                          std::span<const std::array<int, 16>> slots,
                                          BlockSparseMatrix& matrix, ThreadPool* pool,
                                          ElementSchedule* schedule) const {
  if (pool == nullptr || pool->size() == 1 || schedule == nullptr) {
    AddForceAndStiffness(x, data, f, scale, slots, matrix);
    return;
  }
  PLIANT_ASSERT(slots.size() == elements_.size());
  ForceLoopParallel<true>(x, data, f, scale, slots.data(), &matrix, *pool, *schedule);
}

std::vector<std::array<int, 16>> TetrahedronFem::ElementSlots(
    const BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(matrix.num_block_rows() == num_nodes_);
  std::vector<std::array<int, 16>> slots(elements_.size());
  for (size_t e = 0; e < elements_.size(); ++e) {
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) {
        const int na = elements_[e].nodes[a], nb = elements_[e].nodes[b];
        const int k = na <= nb ? matrix.BlockIndex(na, nb) : matrix.BlockIndex(nb, na);
        PLIANT_ASSERT(k >= 0, "matrix pattern lacks an element block");
        slots[e][4 * a + b] = na <= nb ? k : ~k;
      }
    }
  }
  return slots;
}

void TetrahedronFem::AddStiffness(const TetFemData& data, TangentKind kind, double scale,
                                  std::span<const std::array<int, 16>> slots,
                                  BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(slots.size() == elements_.size());
  const bool exact =
      kind == TangentKind::kExact && (method_ == FemMethod::kPolar || method_ == FemMethod::kSvd);
  const int ne = num_elements();
  for (int e = 0; e < ne; ++e) {
    const TetElement& el = elements_[e];
    const Mat3& r = data.rotation[e];
    const Grad g = Gradients(el);
    const double v = el.volume * scale;
    const std::array<int, 16>& slot = slots[e];
    if (exact) {
      // K_ab = V (2 mu (g_a . g_b) I + lambda h_a h_b^T + c G_a M^-1 G_b^T), with h = R g,
      // G_a = R [g_a]x, M = tr(S) I - S, c = lambda tr(S - I) - 2 mu: the dR term of the
      // header's dP, written per block (dR g_a = -R [g_a]x w, w = -M^-1 G_b^T dx_b).
      const Mat3& s = data.stretch[e];
      const double tr_s = s.trace();
      Mat3 m = -s;
      m.diagonal().array() += tr_s;
      const double det_m = m.determinant();
      // (tr S I - S) is singular only when two singular values sum to zero (flattened
      // element); there the rotation derivative is undefined and is left out.
      const bool has_dr = std::abs(det_m) > 1e-12 * std::pow(std::abs(tr_s) + 1e-300, 3);
      const double coef = el.lambda * (tr_s - 3) - 2 * el.mu;
      const Mat3 m_inv = has_dr ? Mat3(coef * m.inverse()) : Mat3::Zero();
      Grad hh;
      hh.noalias() = r * g;
      Mat3 ga[4], qa[4];
      for (int a = 0; a < 4; ++a) {
        Mat3 gx;
        gx << 0, -g(2, a), g(1, a), g(2, a), 0, -g(0, a), -g(1, a), g(0, a), 0;
        ga[a].noalias() = r * gx;
        qa[a].noalias() = ga[a] * m_inv;
      }
      for (int a = 0; a < 4; ++a) {
        for (int b = a; b < 4; ++b) {
          Mat3 k;
          k.noalias() = qa[a] * ga[b].transpose();
          k.noalias() += el.lambda * hh.col(a) * hh.col(b).transpose();
          k.diagonal().array() += 2 * el.mu * g.col(a).dot(g.col(b));
          AddElementBlock(matrix, slot[4 * a + b], v * k);
        }
      }
      continue;
    }
    AddCorotationalBlocks(el, r, scale, slot, matrix);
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

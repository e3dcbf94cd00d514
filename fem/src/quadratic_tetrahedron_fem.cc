#include "pliant/fem/quadratic_tetrahedron_fem.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <tuple>

#include "pliant/core/error.h"

namespace pliant::fem {
namespace {

using Grad10 = Eigen::Matrix<double, 3, kQuadTetNodes>;

// The 55 pairs (i, j), i <= j, of positions in QuadraticScatter::order.
struct Pairs {
  std::array<unsigned char, kQuadTetPairs> i{}, j{};
  constexpr Pairs() {
    int k = 0;
    for (int a = 0; a < kQuadTetNodes; ++a)
      for (int b = a; b < kQuadTetNodes; ++b, ++k) i[k] = a, j[k] = b;
  }
};
constexpr Pairs kPairs;

// dN_a/dL_k of the 10 shape functions at barycentric coordinates l (10 x 4).
Eigen::Matrix<double, kQuadTetNodes, 4> ShapeDerivatives(const double l[4]) {
  Eigen::Matrix<double, kQuadTetNodes, 4> d = Eigen::Matrix<double, kQuadTetNodes, 4>::Zero();
  for (int i = 0; i < 4; ++i) d(i, i) = 4 * l[i] - 1;
  for (int e = 0; e < 6; ++e) {
    const int i = kTetEdges[e][0], j = kTetEdges[e][1];
    d(4 + e, i) = 4 * l[j];
    d(4 + e, j) = 4 * l[i];
  }
  return d;
}

// K_ab accumulated over the quadrature points in a local buffer of 55 row-major blocks.
using ElementBlocks = std::array<double, 9 * kQuadTetPairs>;

// The corotational blocks of one point: w (lambda h_a h_b^T + mu h_b h_a^T + mu g_a.g_b I).
void CorotationalPoint(const Grad10& g, const Mat3& r, double w_lambda, double w_mu,
                       const std::array<unsigned char, kQuadTetNodes>& order, double* k) {
  Grad10 h;
  h.noalias() = r * g;
  for (int p = 0; p < kQuadTetPairs; ++p, k += 9) {
    const int a = order[kPairs.i[p]], b = order[kPairs.j[p]];
    const double d = w_mu * g.col(a).dot(g.col(b));
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v)
        k[3 * u + v] += w_lambda * h(u, a) * h(v, b) + w_mu * h(u, b) * h(v, a) + (u == v ? d : 0);
  }
}

// The exact blocks of one point (polar, svd):
//   w (2 mu g_a.g_b I + lambda h_a h_b^T) - [h_a]x N [h_b]x,  N = w c R M^-1 R^T,
// M = tr(S) I - S, c = lambda tr(S - I) - 2 mu (TetrahedronFem's ExactBlocks, per point).
void ExactPoint(const Grad10& g, const Mat3& r, const Mat3& s, double w, double lambda, double mu,
                const std::array<unsigned char, kQuadTetNodes>& order, double* k) {
  Grad10 h;
  h.noalias() = r * g;
  const double tr_s = s.trace();
  Mat3 m = -s;
  m.diagonal().array() += tr_s;
  const double det_m = m.determinant();
  const double tr_abs = std::abs(tr_s) + 1e-300;
  Mat3 n = Mat3::Zero();
  if (std::abs(det_m) > 1e-12 * (tr_abs * tr_abs * tr_abs))
    n.noalias() = (w * (lambda * (tr_s - 3) - 2 * mu)) * (r * m.inverse() * r.transpose());
  // t_a = [h_a]x N (3x3 per node).
  std::array<Mat3, kQuadTetNodes> t;
  for (int a = 0; a < kQuadTetNodes; ++a) {
    const Vec3 ha = h.col(a);
    for (int c = 0; c < 3; ++c) {
      t[a](0, c) = ha[1] * n(2, c) - ha[2] * n(1, c);
      t[a](1, c) = ha[2] * n(0, c) - ha[0] * n(2, c);
      t[a](2, c) = ha[0] * n(1, c) - ha[1] * n(0, c);
    }
  }
  const double wl = w * lambda, wm2 = 2 * w * mu;
  for (int p = 0; p < kQuadTetPairs; ++p, k += 9) {
    const int a = order[kPairs.i[p]], b = order[kPairs.j[p]];
    const Vec3 hb = h.col(b);
    const double d = wm2 * g.col(a).dot(g.col(b));
    for (int q = 0; q < 3; ++q) {
      const double la = wl * h(q, a);
      const auto tr = t[a].row(q);
      k[3 * q + 0] += (tr[2] * hb[1] - tr[1] * hb[2]) + la * hb[0];
      k[3 * q + 1] += (tr[0] * hb[2] - tr[2] * hb[0]) + la * hb[1];
      k[3 * q + 2] += (tr[1] * hb[0] - tr[0] * hb[1]) + la * hb[2];
    }
    k[0] += d;
    k[4] += d;
    k[8] += d;
  }
}

void Scatter(const ElementBlocks& k, const QuadraticScatter& slots, double scale,
             BlockSparseMatrix& matrix) {
  for (int p = 0; p < kQuadTetPairs; ++p) {
    double* b = matrix.block(slots.slot[p]);
    for (int i = 0; i < 9; ++i) b[i] += scale * k[9 * p + i];
  }
}

std::array<unsigned char, kQuadTetNodes> SortedOrder(const std::array<int, kQuadTetNodes>& n) {
  std::array<unsigned char, kQuadTetNodes> order;
  for (int i = 0; i < kQuadTetNodes; ++i) order[i] = static_cast<unsigned char>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return n[a] < n[b]; });
  return order;
}

// R and S = sym(R^T F) of one point by `method`; true when det F <= 0.
bool Rotation(FemMethod method, const Mat3& f, Mat3& r, Mat3& s) {
  const bool inverted = !(f.determinant() > 0);
  switch (method) {
    case FemMethod::kSmall:
    case FemMethod::kLarge:
      r.setIdentity();
      break;
    case FemMethod::kPolar:
      r = inverted ? InvertibleRotation(f, nullptr) : PolarRotationWarm(f, r);
      break;
    case FemMethod::kSvd:
      r = InvertibleRotation(f, nullptr);
      break;
  }
  const Mat3 rtf = r.transpose() * f;
  s = 0.5 * (rtf + rtf.transpose());
  return inverted;
}

}  // namespace

std::array<int, kQuadTetNodes> QuadraticElementNodes(const TetMesh& mesh, std::size_t e) {
  const int num_nodes = static_cast<int>(mesh.points.size());
  std::array<int, kQuadTetNodes> n;
  for (int c = 0; c < 4; ++c) n[c] = mesh.tetrahedra[e][c];
  for (int k = 0; k < 6; ++k) n[4 + k] = mesh.edge_nodes[e][k];
  for (int v : n)
    PLIANT_CHECK_INPUT(v >= 0 && v < num_nodes, core::SourceLocation{}, "tetrahedron ", e,
                       ": node index ", v, " out of range [0, ", num_nodes, ")");
  return n;
}

std::array<QuadraticPoint, kQuadTetPoints> QuadraticElementPoints(
    const TetMesh& mesh, std::size_t e, const std::array<int, kQuadTetNodes>& n) {
  Eigen::Matrix<double, 3, kQuadTetNodes> xe;
  for (int c = 0; c < kQuadTetNodes; ++c) xe.col(c) = mesh.points[n[c]];
  const double size = (xe.col(1) - xe.col(0)).norm() + (xe.col(2) - xe.col(0)).norm() +
                      (xe.col(3) - xe.col(0)).norm();
  const double a = (5 + 3 * std::sqrt(5.0)) / 20, b = (5 - std::sqrt(5.0)) / 20;
  std::array<QuadraticPoint, kQuadTetPoints> points;
  for (int q = 0; q < kQuadTetPoints; ++q) {
    double l[4] = {b, b, b, b};
    l[q] = a;
    const Eigen::Matrix<double, kQuadTetNodes, 4> dl = ShapeDerivatives(l);
    // Independent coordinates L1..L3 (L0 = 1 - L1 - L2 - L3): dN/dxi_m = dN/dL_m - dN/dL_0.
    Eigen::Matrix<double, kQuadTetNodes, 3> dxi;
    for (int m = 0; m < 3; ++m) dxi.col(m) = dl.col(m + 1) - dl.col(0);
    const Mat3 jac = xe * dxi;  // dX/dxi
    const double det = jac.determinant();
    PLIANT_CHECK_INPUT(det > 1e-10 * size * size * size / 27, core::SourceLocation{},
                       "tetrahedron ", e, " (nodes ", n[0], " ", n[1], " ", n[2], " ", n[3],
                       ") is ", det < 0 ? "inverted" : "degenerate", " at quadrature point ", q,
                       ": Jacobian determinant ", det);
    points[q].grad.noalias() = jac.transpose().inverse() * dxi.transpose();
    points[q].weight = det / 24;  // the reference tetrahedron's volume 1/6, four equal weights
  }
  return points;
}

QuadraticTetFem::QuadraticTetFem(const TetMesh& mesh, const TetFemParameters& p)
    : num_nodes_(static_cast<int>(mesh.points.size())), method_(p.method) {
  const core::SourceLocation here{};
  PLIANT_CHECK_INPUT(mesh.quadratic() && mesh.edge_nodes.size() == mesh.tetrahedra.size(), here,
                     "TetrahedronFEMForceField: quadratic elements need the mid-edge nodes of "
                     "every tetrahedron (", mesh.edge_nodes.size(), " for ",
                     mesh.tetrahedra.size(), ")");
  PLIANT_CHECK_INPUT(p.method != FemMethod::kLarge, here,
                     "TetrahedronFEMForceField: method = 'large' (SOFA's edge frame) is for "
                     "linear tetrahedra; quadratic ones take small, polar or svd");
  const std::size_t nt = mesh.tetrahedra.size();
  TetrahedronFem::CheckMaterial(p, nt);
  nodes_.resize(nt);
  points_.resize(kQuadTetPoints * nt);
  for (std::size_t e = 0; e < nt; ++e) {
    nodes_[e] = QuadraticElementNodes(mesh, e);
    const auto points = QuadraticElementPoints(mesh, e, nodes_[e]);
    std::copy(points.begin(), points.end(), points_.begin() + kQuadTetPoints * e);
  }
  lambda_.resize(nt);
  mu_.resize(nt);
  SetMaterial(p);
}

void QuadraticTetFem::SetMaterial(const TetFemParameters& p) {
  PLIANT_CHECK_INPUT(p.method == method_, core::SourceLocation{},
                     "TetrahedronFEMForceField: SetMaterial cannot change the method");
  TetrahedronFem::CheckMaterial(p, nodes_.size());
  const double nu = p.poisson_ratio;
  for (std::size_t e = 0; e < nodes_.size(); ++e) {
    const double young =
        p.element_young_modulus.empty() ? p.young_modulus : p.element_young_modulus[e];
    std::tie(lambda_[e], mu_[e]) = LameCoefficients(young, nu);
  }
}

double QuadraticTetFem::volume() const {
  double v = 0;
  for (const Point& p : points_) v += p.weight;
  return v;
}

QuadraticTetData QuadraticTetFem::MakeData() const {
  QuadraticTetData d;
  d.rotation.assign(points_.size(), Mat3::Identity());
  d.stretch.assign(points_.size(), Mat3::Identity());
  return d;
}

BlockSparseMatrix QuadraticTetFem::MakePattern() const {
  return BlockSparseMatrix::FromElements(
      num_nodes_, {nodes_.empty() ? nullptr : nodes_.front().data(), nodes_.size() * kQuadTetNodes},
      kQuadTetNodes);
}

std::vector<QuadraticScatter> QuadraticTetFem::ElementSlots(const BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(matrix.num_block_rows() == num_nodes_);
  std::vector<QuadraticScatter> slots(nodes_.size());
  for (std::size_t e = 0; e < nodes_.size(); ++e) {
    QuadraticScatter& s = slots[e];
    s.order = SortedOrder(nodes_[e]);
    for (int k = 0; k < kQuadTetPairs; ++k) {
      s.slot[k] = matrix.BlockIndex(nodes_[e][s.order[kPairs.i[k]]], nodes_[e][s.order[kPairs.j[k]]]);
      PLIANT_ASSERT(s.slot[k] >= 0, "matrix pattern lacks an element block");
    }
  }
  return slots;
}

template <bool kStiffness>
void QuadraticTetFem::ForceLoop(const Eigen::VectorXd& x, QuadraticTetData& data,
                                Eigen::VectorXd& f, double scale, const QuadraticScatter* slots,
                                BlockSparseMatrix* matrix) const {
  PLIANT_ASSERT(x.size() == 3 * num_nodes_ && f.size() == 3 * num_nodes_);
  double energy = 0;
  int inverted = 0;
  ElementBlocks k;
  for (std::size_t e = 0; e < nodes_.size(); ++e) {
    const auto& n = nodes_[e];
    Eigen::Matrix<double, 3, kQuadTetNodes> xe;
    for (int c = 0; c < kQuadTetNodes; ++c) xe.col(c) = x.segment<3>(3 * n[c]);
    Eigen::Matrix<double, 3, kQuadTetNodes> fe = Eigen::Matrix<double, 3, kQuadTetNodes>::Zero();
    if constexpr (kStiffness) k.fill(0.0);
    bool any_inverted = false;
    for (int q = 0; q < kQuadTetPoints; ++q) {
      const std::size_t iq = kQuadTetPoints * e + q;
      const Point& pt = points_[iq];
      const Mat3 F = xe * pt.grad.transpose();
      Mat3& r = data.rotation[iq];
      Mat3 s;
      any_inverted |= Rotation(method_, F, r, s);
      data.stretch[iq] = s;
      Mat3 eps = s;
      eps.diagonal().array() -= 1.0;
      const double tr = eps.trace();
      energy += pt.weight * (mu_[e] * eps.squaredNorm() + 0.5 * lambda_[e] * tr * tr);
      Mat3 sigma = (2 * mu_[e]) * eps;
      sigma.diagonal().array() += lambda_[e] * tr;
      fe.noalias() -= (pt.weight * (r * sigma)) * pt.grad;
      if constexpr (kStiffness)
        CorotationalPoint(pt.grad, r, pt.weight * lambda_[e], pt.weight * mu_[e], slots[e].order,
                          k.data());
    }
    for (int c = 0; c < kQuadTetNodes; ++c) f.segment<3>(3 * n[c]) += fe.col(c);
    if constexpr (kStiffness) Scatter(k, slots[e], scale, *matrix);
    inverted += any_inverted ? 1 : 0;
  }
  data.energy = energy;
  data.num_inverted = inverted;
}

void QuadraticTetFem::AddForce(const Eigen::VectorXd& x, QuadraticTetData& data,
                               Eigen::VectorXd& f) const {
  ForceLoop<false>(x, data, f, 0.0, nullptr, nullptr);
}

void QuadraticTetFem::AddForceAndStiffness(const Eigen::VectorXd& x, QuadraticTetData& data,
                                           Eigen::VectorXd& f, double scale,
                                           std::span<const QuadraticScatter> slots,
                                           BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(slots.size() == nodes_.size());
  ForceLoop<true>(x, data, f, scale, slots.data(), &matrix);
}

void QuadraticTetFem::AddStiffness(const QuadraticTetData& data, TangentKind kind, double scale,
                                   std::span<const QuadraticScatter> slots,
                                   BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(slots.size() == nodes_.size());
  const bool exact =
      kind == TangentKind::kExact && (method_ == FemMethod::kPolar || method_ == FemMethod::kSvd);
  ElementBlocks k;
  for (std::size_t e = 0; e < nodes_.size(); ++e) {
    k.fill(0.0);
    for (int q = 0; q < kQuadTetPoints; ++q) {
      const std::size_t iq = kQuadTetPoints * e + q;
      const Point& pt = points_[iq];
      if (exact)
        ExactPoint(pt.grad, data.rotation[iq], data.stretch[iq], pt.weight, lambda_[e], mu_[e],
                   slots[e].order, k.data());
      else
        CorotationalPoint(pt.grad, data.rotation[iq], pt.weight * lambda_[e], pt.weight * mu_[e],
                          slots[e].order, k.data());
    }
    Scatter(k, slots[e], scale, matrix);
  }
}

double QuadraticTetFem::Energy(const Eigen::VectorXd& x) const {
  QuadraticTetData data = MakeData();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
  // Cold rotations: polar falls back to the robust iteration, so the energy is the same.
  AddForce(x, data, f);
  return data.energy;
}

}  // namespace pliant::fem

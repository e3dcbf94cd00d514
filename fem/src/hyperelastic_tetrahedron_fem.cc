#include "pliant/fem/hyperelastic_tetrahedron_fem.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <tuple>

#include "pliant/core/error.h"
#include "pliant/fem/quadratic_tetrahedron_fem.h"

namespace pliant::fem {
namespace {

constexpr int Pairs(int n) { return n * (n + 1) / 2; }

// One point's P = F S and energy density of the St Venant-Kirchhoff law; S returned too.
double StVenantKirchhoff(const Mat3& f, double lambda, double mu, Mat3& s, Mat3& p) {
  Mat3 e = 0.5 * (f.transpose() * f);
  e.diagonal().array() -= 0.5;
  const double tr = e.trace();
  s = (2 * mu) * e;
  s.diagonal().array() += lambda * tr;
  p.noalias() = f * s;
  return mu * e.squaredNorm() + 0.5 * lambda * tr * tr;
}

// dP/dF of the St Venant-Kirchhoff law at F (S its stress), 9 x 9 with row 3 i + k for P_ik
// and column 3 j + l for F_jl:
//   A = delta_ij S_lk + lambda F_ik F_jl + mu F_il F_jk + mu (F F^T)_ij delta_kl,
// symmetric, with its negative eigenvalues set to zero [Teran, Sifakis, Irving & Fedkiw 2005].
using Mat9 = Eigen::Matrix<double, 9, 9>;
Mat9 ProjectedStressDerivative(const Mat3& f, const Mat3& s, double lambda, double mu) {
  const Mat3 ff = f * f.transpose();
  Mat9 a;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j)
        for (int l = 0; l < 3; ++l)
          a(3 * i + k, 3 * j + l) = (i == j ? s(l, k) : 0) + lambda * f(i, k) * f(j, l) +
                                    mu * f(i, l) * f(j, k) + (k == l ? mu * ff(i, j) : 0);
  const Eigen::SelfAdjointEigenSolver<Mat9> eig(a);
  const Eigen::Matrix<double, 9, 1> clamped = eig.eigenvalues().cwiseMax(0.0);
  return eig.eigenvectors() * clamped.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

HyperelasticTetFem::HyperelasticTetFem(const TetMesh& mesh, const TetFemParameters& p)
    : num_nodes_(static_cast<int>(mesh.points.size())), law_(p.law) {
  const core::SourceLocation here{};
  PLIANT_CHECK_INPUT(p.law != MaterialLaw::kCorotated, here,
                     "TetrahedronFEMForceField: the corotated law is TetrahedronFem's");
  const std::size_t nt = mesh.tetrahedra.size();
  TetrahedronFem::CheckMaterial(p, nt);
  if (mesh.quadratic()) {
    PLIANT_CHECK_INPUT(mesh.edge_nodes.size() == nt, here,
                       "TetrahedronFEMForceField: quadratic elements need the mid-edge nodes of "
                       "every tetrahedron (", mesh.edge_nodes.size(), " for ", nt, ")");
    nodes_per_element_ = kQuadTetNodes;
    points_per_element_ = kQuadTetPoints;
  }
  const int n = nodes_per_element_, np = points_per_element_;
  element_nodes_.resize(nt * n);
  grad_.resize(nt * np * 3 * n);
  weight_.resize(nt * np);
  for (std::size_t e = 0; e < nt; ++e) {
    int* nodes = &element_nodes_[e * n];
    double* grad = &grad_[e * np * 3 * n];
    if (n == kQuadTetNodes) {
      const auto qn = QuadraticElementNodes(mesh, e);
      std::copy(qn.begin(), qn.end(), nodes);
      const auto points = QuadraticElementPoints(mesh, e, qn);
      for (int q = 0; q < np; ++q) {
        Eigen::Map<Eigen::Matrix<double, 3, kQuadTetNodes>>(grad + q * 3 * n) = points[q].grad;
        weight_[e * np + q] = points[q].weight;
      }
      continue;
    }
    for (int c = 0; c < 4; ++c) {
      nodes[c] = mesh.tetrahedra[e][c];
      PLIANT_CHECK_INPUT(nodes[c] >= 0 && nodes[c] < num_nodes_, here, "tetrahedron ", e,
                         ": node index ", nodes[c], " out of range [0, ", num_nodes_, ")");
    }
    Mat3 dm;
    for (int c = 0; c < 3; ++c) dm.col(c) = mesh.points[nodes[c + 1]] - mesh.points[nodes[0]];
    const double det = dm.determinant();
    const double size = dm.colwise().norm().sum();
    PLIANT_CHECK_INPUT(det > 1e-10 * size * size * size / 27, here, "tetrahedron ", e, " (nodes ",
                       nodes[0], " ", nodes[1], " ", nodes[2], " ", nodes[3], ") is ",
                       det < 0 ? "inverted" : "degenerate", ": volume ", det / 6);
    // G_a for a = 1..3 are the rows of D_m^-1; G_0 = -(G_1 + G_2 + G_3).
    const Mat3 dm_inv = dm.inverse();
    Eigen::Map<Eigen::Matrix<double, 3, 4>> g(grad);
    g.rightCols<3>() = dm_inv.transpose();
    g.col(0) = -g.rightCols<3>().rowwise().sum();
    weight_[e] = det / 6;
  }
  lambda_.resize(nt);
  mu_.resize(nt);
  SetMaterial(p);
}

void HyperelasticTetFem::SetMaterial(const TetFemParameters& p) {
  PLIANT_CHECK_INPUT(p.law == law_, core::SourceLocation{},
                     "TetrahedronFEMForceField: SetMaterial cannot change the material law");
  const std::size_t nt = lambda_.size();
  TetrahedronFem::CheckMaterial(p, nt);
  for (std::size_t e = 0; e < nt; ++e) {
    const double young =
        p.element_young_modulus.empty() ? p.young_modulus : p.element_young_modulus[e];
    std::tie(lambda_[e], mu_[e]) = LameCoefficients(young, p.poisson_ratio);
  }
}

HyperelasticTetData HyperelasticTetFem::MakeData() const {
  HyperelasticTetData d;
  d.deformation_gradient.assign(weight_.size(), Mat3::Identity());
  return d;
}

BlockSparseMatrix HyperelasticTetFem::MakePattern() const {
  return BlockSparseMatrix::FromElements(num_nodes_, element_nodes_, nodes_per_element_);
}

std::vector<int> HyperelasticTetFem::ElementSlots(const BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(matrix.num_block_rows() == num_nodes_);
  const int n = nodes_per_element_;
  std::vector<int> slots;
  slots.reserve(num_elements() * Pairs(n));
  for (int e = 0; e < num_elements(); ++e) {
    const int* nodes = &element_nodes_[e * n];
    for (int a = 0; a < n; ++a)
      for (int b = a; b < n; ++b) {
        // The matrix stores the upper block triangle: (min, max) of the global indices.
        const int i = std::min(nodes[a], nodes[b]), j = std::max(nodes[a], nodes[b]);
        slots.push_back(matrix.BlockIndex(i, j));
        PLIANT_ASSERT(slots.back() >= 0, "matrix pattern lacks an element block");
      }
  }
  return slots;
}

template <int kNodes, bool kForce, bool kStiffness>
void HyperelasticTetFem::Loop(const Eigen::VectorXd* x, HyperelasticTetData& data,
                              Eigen::VectorXd* f, double scale, const int* slots,
                              BlockSparseMatrix* matrix, bool projected) const {
  using Grad = Eigen::Matrix<double, 3, kNodes>;
  constexpr int kPairs = Pairs(kNodes);
  const int np = points_per_element_;
  double energy = 0;
  int inverted = 0;
  std::array<double, 9 * kPairs> k;
  for (int e = 0; e < num_elements(); ++e) {
    const int* nodes = &element_nodes_[e * kNodes];
    Grad fe = Grad::Zero();
    Grad xe;
    if constexpr (kForce)
      for (int c = 0; c < kNodes; ++c) xe.col(c) = x->template segment<3>(3 * nodes[c]);
    if constexpr (kStiffness) k.fill(0.0);
    bool any_inverted = false;
    const double lambda = lambda_[e], mu = mu_[e];
    for (int q = 0; q < np; ++q) {
      const std::size_t iq = static_cast<std::size_t>(e) * np + q;
      const Eigen::Map<const Grad> g(&grad_[iq * 3 * kNodes]);
      const double w = weight_[iq];
      Mat3& F = data.deformation_gradient[iq];
      if constexpr (kForce) F.noalias() = xe * g.transpose();
      Mat3 s, p;
      const double psi = StVenantKirchhoff(F, lambda, mu, s, p);
      if constexpr (kForce) {
        any_inverted |= !(F.determinant() > 0);
        energy += w * psi;
        fe.noalias() -= (w * p) * g;
      }
      if (kStiffness && projected) {
        // K_ab[u][v] = w sum_{k,l} A(3u + k, 3v + l) G_a[k] G_b[l], A projected.
        const Mat9 pa = ProjectedStressDerivative(F, s, lambda, mu);
        double* kp = k.data();
        for (int a = 0; a < kNodes; ++a)
          for (int b = a; b < kNodes; ++b, kp += 9) {
            const bool swap = nodes[a] > nodes[b];
            const int r = swap ? b : a, c = swap ? a : b;
            for (int u = 0; u < 3; ++u)
              for (int v = 0; v < 3; ++v)
                kp[3 * u + v] +=
                    w * g.col(r).dot(pa.block<3, 3>(3 * u, 3 * v) * g.col(c));
          }
      } else if constexpr (kStiffness) {
        // Block (a, b): w [(G_a^T S G_b) I + lambda h_a h_b^T + mu h_b h_a^T + mu (G_a.G_b) F F^T],
        // h = F G (the header's formula), for local a <= b; transposed where the global order
        // of the pair is reversed (the matrix stores the block of (min, max)).
        const Grad h = F * g;
        const Grad sg = s * g;
        const Mat3 ff = F * F.transpose();
        double* kp = k.data();
        for (int a = 0; a < kNodes; ++a)
          for (int b = a; b < kNodes; ++b, kp += 9) {
            const bool swap = nodes[a] > nodes[b];
            const int r = swap ? b : a, c = swap ? a : b;
            const double geo = w * g.col(a).dot(sg.col(b));
            const double dot = w * mu * g.col(a).dot(g.col(b));
            for (int u = 0; u < 3; ++u)
              for (int v = 0; v < 3; ++v)
                kp[3 * u + v] += w * (lambda * h(u, r) * h(v, c) + mu * h(u, c) * h(v, r)) +
                                 dot * ff(u, v) + (u == v ? geo : 0);
          }
      }
    }
    if constexpr (kForce) {
      for (int c = 0; c < kNodes; ++c) f->template segment<3>(3 * nodes[c]) += fe.col(c);
      inverted += any_inverted ? 1 : 0;
    }
    if constexpr (kStiffness) {
      const int* es = slots + static_cast<std::size_t>(e) * kPairs;
      for (int pr = 0; pr < kPairs; ++pr) {
        double* b = matrix->block(es[pr]);
        for (int i = 0; i < 9; ++i) b[i] += scale * k[9 * pr + i];
      }
    }
  }
  if constexpr (kForce) {
    data.energy = energy;
    data.num_inverted = inverted;
  }
}

void HyperelasticTetFem::Dispatch(const Eigen::VectorXd* x, HyperelasticTetData& data,
                                  Eigen::VectorXd* f, double scale, const int* slots,
                                  BlockSparseMatrix* matrix, bool force, bool stiffness,
                                  bool projected) const {
  const bool quadratic = nodes_per_element_ == kQuadTetNodes;
  if (force && stiffness) {
    quadratic ? Loop<kQuadTetNodes, true, true>(x, data, f, scale, slots, matrix, projected)
              : Loop<4, true, true>(x, data, f, scale, slots, matrix, projected);
  } else if (force) {
    quadratic ? Loop<kQuadTetNodes, true, false>(x, data, f, scale, slots, matrix, false)
              : Loop<4, true, false>(x, data, f, scale, slots, matrix, false);
  } else {
    quadratic ? Loop<kQuadTetNodes, false, true>(x, data, f, scale, slots, matrix, projected)
              : Loop<4, false, true>(x, data, f, scale, slots, matrix, projected);
  }
}

void HyperelasticTetFem::AddForce(const Eigen::VectorXd& x, HyperelasticTetData& data,
                                  Eigen::VectorXd& f) const {
  PLIANT_ASSERT(x.size() == 3 * num_nodes_ && f.size() == 3 * num_nodes_);
  Dispatch(&x, data, &f, 0.0, nullptr, nullptr, true, false, false);
}

void HyperelasticTetFem::AddStiffness(const HyperelasticTetData& data, TangentKind kind,
                                      double scale, std::span<const int> slots,
                                      BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(slots.size() == static_cast<std::size_t>(num_elements()) *
                                    Pairs(nodes_per_element_));
  // The stiffness-only pass reads F and writes nothing into data.
  Dispatch(nullptr, const_cast<HyperelasticTetData&>(data), nullptr, scale, slots.data(),
           &matrix, false, true, kind == TangentKind::kCorotational);
}

void HyperelasticTetFem::AddForceAndStiffness(const Eigen::VectorXd& x, HyperelasticTetData& data,
                                              Eigen::VectorXd& f, double scale,
                                              std::span<const int> slots,
                                              BlockSparseMatrix& matrix) const {
  PLIANT_ASSERT(x.size() == 3 * num_nodes_ && f.size() == 3 * num_nodes_);
  PLIANT_ASSERT(slots.size() == static_cast<std::size_t>(num_elements()) *
                                    Pairs(nodes_per_element_));
  Dispatch(&x, data, &f, scale, slots.data(), &matrix, true, true, false);
}

double HyperelasticTetFem::Energy(const Eigen::VectorXd& x) const {
  HyperelasticTetData data = MakeData();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(x.size());
  AddForce(x, data, f);
  return data.energy;
}

}  // namespace pliant::fem

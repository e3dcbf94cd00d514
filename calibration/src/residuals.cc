#include "pliant/calibration/residuals.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>

#include "pliant/core/error.h"

namespace pliant::calibration {

namespace {

struct Adaptor {
  const std::vector<Eigen::Vector3d>* points;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>,
                                                 Adaptor, 3, std::size_t>;

}  // namespace

struct PointTree::Impl {
  std::vector<Eigen::Vector3d> points;
  Adaptor adaptor{&points};
  std::unique_ptr<Tree> tree;
};

PointTree::PointTree(std::vector<Eigen::Vector3d> points) : impl_(std::make_unique<Impl>()) {
  impl_->points = std::move(points);
  impl_->adaptor.points = &impl_->points;
  if (!impl_->points.empty()) {
    impl_->tree = std::make_unique<Tree>(3, impl_->adaptor,
                                         nanoflann::KDTreeSingleIndexAdaptorParams(10));
    impl_->tree->buildIndex();
  }
}
PointTree::~PointTree() = default;
PointTree::PointTree(PointTree&&) noexcept = default;
PointTree& PointTree::operator=(PointTree&&) noexcept = default;

int PointTree::Nearest(const Eigen::Vector3d& query, double* squared_distance) const {
  PLIANT_ASSERT(impl_->tree != nullptr, "PointTree::Nearest on an empty tree");
  std::size_t index = 0;
  double d2 = 0;
  nanoflann::KNNResultSet<double, std::size_t> result(1);
  result.init(&index, &d2);
  impl_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (squared_distance) *squared_distance = d2;
  return static_cast<int>(index);
}

const std::vector<Eigen::Vector3d>& PointTree::points() const { return impl_->points; }

std::vector<Eigen::Vector3d> PointTree::EstimateNormals(int k) const {
  const auto& p = impl_->points;
  std::vector<Eigen::Vector3d> n(p.size(), Eigen::Vector3d::UnitZ());
  if (p.size() < 3) return n;
  const std::size_t kk = std::min<std::size_t>(std::max(k, 3), p.size());
  std::vector<std::size_t> idx(kk);
  std::vector<double> d2(kk);
  for (std::size_t i = 0; i < p.size(); ++i) {
    nanoflann::KNNResultSet<double, std::size_t> result(kk);
    result.init(idx.data(), d2.data());
    impl_->tree->findNeighbors(result, p[i].data(), nanoflann::SearchParams());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < kk; ++j) mean += p[idx[j]];
    mean /= static_cast<double>(kk);
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < kk; ++j) c += (p[idx[j]] - mean) * (p[idx[j]] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(c);
    n[i] = eig.eigenvectors().col(0).normalized();
  }
  return n;
}
bool PointTree::empty() const { return impl_->points.empty(); }

ChamferResult ChamferError(const std::vector<Eigen::Vector3d>& x, const std::vector<bool>& visible,
                           const PointTree& cloud, double alpha) {
  PLIANT_ASSERT(x.size() == visible.size(), "positions and visibility differ in size");
  ChamferResult r;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.vertex_residual.assign(x.size(), nan);
  std::vector<Eigen::Vector3d> xv;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (visible[i]) xv.push_back(x[i]);
  r.n_visible = static_cast<int>(xv.size());
  r.n_cloud = static_cast<int>(cloud.points().size());
  if (xv.empty() || cloud.empty()) {
    r.error = std::numeric_limits<double>::infinity();
    r.cloud_residual.assign(cloud.points().size(), nan);
    return r;
  }
  double sx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!visible[i]) continue;
    double d2 = 0;
    cloud.Nearest(x[i], &d2);
    sx += d2;
    r.vertex_residual[i] = std::sqrt(d2);
  }
  const PointTree vertices(std::move(xv));
  double sy = 0;
  r.cloud_residual.resize(cloud.points().size());
  for (std::size_t j = 0; j < cloud.points().size(); ++j) {
    double d2 = 0;
    vertices.Nearest(cloud.points()[j], &d2);
    sy += d2;
    r.cloud_residual[j] = std::sqrt(d2);
  }
  r.term_x = sx / r.n_visible;
  r.term_y = sy / r.n_cloud;
  r.error = r.term_x + alpha * r.term_y;
  return r;
}

ChamferResult ChamferError(const std::vector<Eigen::Vector3d>& model_x,
                           const std::vector<Eigen::Vector3d>& model_y, const PointTree& cloud,
                           double alpha, const std::vector<Eigen::Vector3d>* cloud_normals,
                           const std::vector<Eigen::Vector3d>* model_y_normals) {
  ChamferResult r;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.n_visible = static_cast<int>(model_x.size());
  r.n_cloud = static_cast<int>(cloud.points().size());
  if (model_x.empty() || model_y.empty() || cloud.empty()) {
    r.error = std::numeric_limits<double>::infinity();
    r.vertex_residual.assign(model_x.size(), nan);
    r.cloud_residual.assign(cloud.points().size(), nan);
    return r;
  }
  double sx = 0;
  r.vertex_residual.resize(model_x.size());
  for (std::size_t i = 0; i < model_x.size(); ++i) {
    double d2 = 0;
    const int j = cloud.Nearest(model_x[i], &d2);
    if (cloud_normals) {
      const double d = (*cloud_normals)[j].dot(model_x[i] - cloud.points()[j]);
      d2 = d * d;
    }
    sx += d2;
    r.vertex_residual[i] = std::sqrt(d2);
  }
  const PointTree tree(model_y);
  double sy = 0;
  r.cloud_residual.resize(cloud.points().size());
  for (std::size_t j = 0; j < cloud.points().size(); ++j) {
    double d2 = 0;
    const int i = tree.Nearest(cloud.points()[j], &d2);
    if (model_y_normals) {
      const double d = (*model_y_normals)[i].dot(cloud.points()[j] - model_y[i]);
      d2 = d * d;
    }
    sy += d2;
    r.cloud_residual[j] = std::sqrt(d2);
  }
  r.term_x = sx / r.n_visible;
  r.term_y = sy / r.n_cloud;
  r.error = r.term_x + alpha * r.term_y;
  return r;
}

}  // namespace pliant::calibration

#include "pliant/calibration/residuals.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <nanoflann.hpp>

#include "pliant/core/error.h"
#include "pliant/fem/closest_point.h"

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

void PointTree::WithinRadius(const Eigen::Vector3d& query, double squared_radius,
                             std::vector<std::pair<std::size_t, double>>* found) const {
  found->clear();
  if (!impl_->tree) return;
  nanoflann::SearchParams params;
  params.sorted = false;
  impl_->tree->radiusSearch(query.data(), squared_radius, *found, params);
}

const std::vector<Eigen::Vector3d>& PointTree::points() const { return impl_->points; }

bool PointTree::empty() const { return impl_->points.empty(); }

ChamferResult ChamferError(const std::vector<Eigen::Vector3d>& x, const std::vector<bool>& visible,
                           const PointTree& cloud, double alpha) {
  PLIANT_ASSERT(x.size() == visible.size(), "positions and visibility differ in size");
  std::vector<Eigen::Vector3d> xv;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (visible[i]) xv.push_back(x[i]);
  ChamferResult r = ChamferError(xv, xv, cloud, alpha);
  // Residuals per mesh vertex: NaN for the hidden ones.
  std::vector<double> per_visible = std::move(r.vertex_residual);
  r.vertex_residual.assign(x.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0, k = 0; i < x.size(); ++i)
    if (visible[i]) r.vertex_residual[i] = per_visible[k++];
  return r;
}

ChamferResult ChamferError(const std::vector<Eigen::Vector3d>& model_x,
                           const std::vector<Eigen::Vector3d>& model_y, const PointTree& cloud,
                           double alpha) {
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
    cloud.Nearest(model_x[i], &d2);
    sx += d2;
    r.vertex_residual[i] = std::sqrt(d2);
  }
  const PointTree tree(model_y);
  double sy = 0;
  r.cloud_residual.resize(cloud.points().size());
  for (std::size_t j = 0; j < cloud.points().size(); ++j) {
    double d2 = 0;
    tree.Nearest(cloud.points()[j], &d2);
    sy += d2;
    r.cloud_residual[j] = std::sqrt(d2);
  }
  r.term_x = sx / r.n_visible;
  r.term_y = sy / r.n_cloud;
  r.error = r.term_x + alpha * r.term_y;
  return r;
}

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return fem::ClosestPointOnTriangle(p, a, b, c).point;
}

struct SurfaceDistance::Impl {
  std::vector<Eigen::Vector3d> corners;  // 3 per flagged triangle
  std::vector<int> owner;                // triangle (0..n-1 of the flagged) of each sample
  double reach = 0;                      // r_max: every triangle point is this near a sample
  PointTree samples{std::vector<Eigen::Vector3d>{}};
  mutable std::vector<std::pair<std::size_t, double>> found;
  mutable std::vector<int> seen;         // query stamp per triangle
  mutable int stamp = 0;

  // Calls f(t, p) once for every triangle t (0..n-1 of the flagged) other than `skip` with a
  // sample within `search` of q, p its point nearest to q.
  template <class F>
  void ForEachCandidate(const Eigen::Vector3d& q, double search, int skip, F&& f) const {
    samples.WithinRadius(q, search * search, &found);
    const int now = ++stamp;
    if (skip >= 0) seen[skip] = now;
    for (const auto& [index, unused] : found) {
      const int t = owner[index];
      if (seen[t] == now) continue;
      seen[t] = now;
      f(t, ClosestPointOnTriangle(q, corners[3 * t], corners[3 * t + 1], corners[3 * t + 2]));
    }
  }
};

SurfaceDistance::SurfaceDistance(const std::vector<Eigen::Vector3d>& x,
                                 const std::vector<fem::Triangle>& triangles,
                                 const std::vector<bool>& use, int samples_per_edge)
    : impl_(std::make_unique<Impl>()) {
  PLIANT_ASSERT(use.size() == triangles.size(), "one flag per triangle");
  const int k = std::max(1, samples_per_edge);
  std::vector<Eigen::Vector3d> pts;
  for (std::size_t f = 0; f < triangles.size(); ++f) {
    if (!use[f]) continue;
    const auto& t = triangles[f];
    const Eigen::Vector3d &a = x[t[0]], &b = x[t[1]], &c = x[t[2]];
    const int id = static_cast<int>(impl_->corners.size() / 3);
    impl_->corners.insert(impl_->corners.end(), {a, b, c});
    // The k-subdivision's vertices: each sub-triangle has edges of at most L / k, and a point
    // of a triangle is within (longest edge) / sqrt(3) of one of its vertices.
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    impl_->reach = std::max(impl_->reach, longest / k / std::sqrt(3.0));
    for (int i = 0; i <= k; ++i)
      for (int j = 0; i + j <= k; ++j) {
        pts.push_back((i * a + j * b + (k - i - j) * c) / double(k));
        impl_->owner.push_back(id);
      }
  }
  impl_->reach *= 1 + 1e-9;
  impl_->samples = PointTree(std::move(pts));
  impl_->seen.assign(impl_->corners.size() / 3, -1);
}
SurfaceDistance::~SurfaceDistance() = default;
SurfaceDistance::SurfaceDistance(SurfaceDistance&&) noexcept = default;
SurfaceDistance& SurfaceDistance::operator=(SurfaceDistance&&) noexcept = default;
bool SurfaceDistance::empty() const { return impl_->corners.empty(); }
int SurfaceDistance::num_triangles() const { return static_cast<int>(impl_->corners.size() / 3); }

double SurfaceDistance::SquaredDistance(const Eigen::Vector3d& q, Eigen::Vector3d* closest,
                                        Eigen::Vector3d* normal) const {
  PLIANT_ASSERT(!empty(), "SurfaceDistance on an empty surface");
  // The nearest sample's own triangle bounds the answer: d_t <= |q - sample|. A triangle
  // nearer than d_t has a point within d_t of q, and that point is within `reach` of one of
  // the triangle's samples: every candidate has a sample within d_t + reach.
  const int first = impl_->owner[impl_->samples.Nearest(q, nullptr)];
  Eigen::Vector3d best_point = ClosestPointOnTriangle(q, impl_->corners[3 * first],
                                                      impl_->corners[3 * first + 1],
                                                      impl_->corners[3 * first + 2]);
  double best = (best_point - q).squaredNorm();
  int best_triangle = first;
  impl_->ForEachCandidate(q, std::sqrt(best) + impl_->reach, first,
                          [&](int t, const Eigen::Vector3d& p) {
                            const double e2 = (p - q).squaredNorm();
                            if (e2 < best) best = e2, best_point = p, best_triangle = t;
                          });
  if (closest) *closest = best_point;
  if (normal) {
    const Eigen::Vector3d* c = &impl_->corners[3 * best_triangle];
    const Eigen::Vector3d n = (c[1] - c[0]).cross(c[2] - c[0]);
    const double len = n.norm();
    *normal = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  return best;
}

struct CloudSurfaceDistance::Impl {
  std::vector<fem::Triangle> triangles;
  double min_radius = 0, max_radius = 0, radius = 0;
  int samples_per_edge = 4;
  std::vector<std::pair<std::size_t, double>> found;
  std::vector<double> distances;   // for the percentile
  Stats stats;
};

CloudSurfaceDistance::CloudSurfaceDistance(std::vector<fem::Triangle> triangles,
                                           double min_radius, double max_radius,
                                           int samples_per_edge)
    : impl_(std::make_unique<Impl>()) {
  PLIANT_ASSERT(min_radius > 0 && max_radius >= min_radius,
                "CloudSurfaceDistance: need 0 < min_radius <= max_radius");
  impl_->triangles = std::move(triangles);
  impl_->min_radius = min_radius;
  impl_->max_radius = max_radius;
  impl_->radius = max_radius;  // the first call knows nothing of the distances
  impl_->samples_per_edge = samples_per_edge;
}
CloudSurfaceDistance::~CloudSurfaceDistance() = default;
CloudSurfaceDistance::CloudSurfaceDistance(CloudSurfaceDistance&&) noexcept = default;
CloudSurfaceDistance& CloudSurfaceDistance::operator=(CloudSurfaceDistance&&) noexcept = default;
const CloudSurfaceDistance::Stats& CloudSurfaceDistance::stats() const { return impl_->stats; }

void CloudSurfaceDistance::SquaredDistances(const std::vector<Eigen::Vector3d>& x,
                                            const std::vector<bool>& use,
                                            const PointTree& tree, std::vector<double>* d2) {
  Impl& m = *impl_;
  PLIANT_ASSERT(use.size() == m.triangles.size(), "one flag per triangle");
  const std::vector<Eigen::Vector3d>& cloud = tree.points();
  ++m.stats.calls;
  const double inf = std::numeric_limits<double>::infinity();
  d2->assign(cloud.size(), inf);
  const double rho = m.radius;
  m.stats.radius = rho;
  for (std::size_t f = 0; f < m.triangles.size(); ++f) {
    if (!use[f]) continue;
    const fem::Triangle& t = m.triangles[f];
    const Eigen::Vector3d &a = x[t[0]], &b = x[t[1]], &c = x[t[2]];
    const Eigen::Vector3d centre = (a + b + c) / 3.0;
    const double r = std::sqrt(std::max({(a - centre).squaredNorm(), (b - centre).squaredNorm(),
                                         (c - centre).squaredNorm()}));
    const double search = (r + rho) * (1 + 1e-9);
    tree.WithinRadius(centre, search * search, &m.found);
    for (const auto& [j, s2] : m.found) {
      // No point of the triangle is nearer than |q - centre| - r: skip a pair that cannot win
      // (the bound shrunk by 1e-9, so that its rounding never skips a winner).
      const double lower = (std::sqrt(s2) - r) * (1 - 1e-9);
      double& best = (*d2)[j];
      if (lower > 0 && lower * lower >= best) continue;
      const Eigen::Vector3d& q = cloud[j];
      best = std::min(best, (ClosestPointOnTriangle(q, a, b, c) - q).squaredNorm());
      ++m.stats.pairs;
    }
  }
  // The points without a triangle within rho: full queries.
  const double accept = rho * rho;
  std::optional<SurfaceDistance> full;
  long fallbacks = 0;
  for (std::size_t j = 0; j < cloud.size(); ++j) {
    if ((*d2)[j] <= accept) continue;
    if (!full) full.emplace(x, m.triangles, use, m.samples_per_edge);
    (*d2)[j] = full->SquaredDistance(cloud[j]);
    ++fallbacks;
  }
  m.stats.fallbacks += fallbacks;
  m.stats.swept += static_cast<long>(cloud.size()) - fallbacks;
  // The next call's rho: the balls of the 95th percentile, a little widened.
  if (!cloud.empty()) {
    m.distances.assign(d2->begin(), d2->end());
    const auto q95 = m.distances.begin() + static_cast<std::ptrdiff_t>(0.95 * (m.distances.size() - 1));
    std::nth_element(m.distances.begin(), q95, m.distances.end());
    m.radius = std::clamp(1.25 * std::sqrt(*q95), m.min_radius, m.max_radius);
  }
}

namespace {

// Eq. (4) with the first term point to plane (see SurfaceChamferError) and the second term's
// squared distances given.
ChamferResult SurfaceChamfer(const SurfacePoints& model_x, const PointTree& cloud, double alpha,
                             const std::function<void(std::vector<double>*)>& cloud_d2) {
  PLIANT_ASSERT(model_x.normal_start.size() == model_x.points.size() + 1,
                "SurfacePoints: one normal range per point");
  ChamferResult r;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.n_visible = model_x.size();
  r.n_cloud = static_cast<int>(cloud.points().size());
  if (model_x.points.empty() || !cloud_d2 || cloud.empty()) {
    r.error = std::numeric_limits<double>::infinity();
    r.vertex_residual.assign(model_x.points.size(), nan);
    r.cloud_residual.assign(cloud.points().size(), nan);
    return r;
  }
  double sx = 0;
  r.vertex_residual.resize(model_x.points.size());
  for (std::size_t i = 0; i < model_x.points.size(); ++i) {
    const Eigen::Vector3d& x = model_x.points[i];
    const Eigen::Vector3d dx = x - cloud.points()[cloud.Nearest(x, nullptr)];
    double d = dx.norm();  // no plane given: point to point
    for (int k = model_x.normal_start[i]; k < model_x.normal_start[i + 1]; ++k)
      d = std::min(d, std::abs(model_x.normals[k].dot(dx)));
    sx += d * d;
    r.vertex_residual[i] = d;
  }
  std::vector<double> d2;
  cloud_d2(&d2);
  double sy = 0;
  r.cloud_residual.resize(cloud.points().size());
  for (std::size_t j = 0; j < cloud.points().size(); ++j) {
    sy += d2[j];
    r.cloud_residual[j] = std::sqrt(d2[j]);
  }
  r.term_x = sx / r.n_visible;
  r.term_y = sy / r.n_cloud;
  r.error = r.term_x + alpha * r.term_y;
  return r;
}

}  // namespace

ChamferResult SurfaceChamferError(const SurfacePoints& model_x,
                                  const SurfaceDistance& model_surface, const PointTree& cloud,
                                  double alpha) {
  if (model_surface.empty()) return SurfaceChamfer(model_x, cloud, alpha, nullptr);
  return SurfaceChamfer(model_x, cloud, alpha, [&](std::vector<double>* d2) {
    d2->resize(cloud.points().size());
    for (std::size_t j = 0; j < d2->size(); ++j)
      (*d2)[j] = model_surface.SquaredDistance(cloud.points()[j]);
  });
}

ChamferResult SurfaceChamferError(const SurfacePoints& model_x, CloudSurfaceDistance& distances,
                                  const std::vector<Eigen::Vector3d>& x,
                                  const std::vector<bool>& use, const PointTree& cloud,
                                  double alpha) {
  if (std::find(use.begin(), use.end(), true) == use.end())
    return SurfaceChamfer(model_x, cloud, alpha, nullptr);
  return SurfaceChamfer(model_x, cloud, alpha, [&](std::vector<double>* d2) {
    distances.SquaredDistances(x, use, cloud, d2);
  });
}

}  // namespace pliant::calibration

// The cloud pipeline on PCL: crop, support-plane removal (RANSAC with the manifest's plane as a
// prior), statistical outlier removal, voxel grid; point-to-plane ICP; noise estimation. The
// only translation unit of the module that includes PCL headers (they compile slowly).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <nanoflann.hpp>

#include "pliant/calibration/clouds.h"
#include "pliant/core/error.h"

namespace pliant::calibration {

namespace {

using PclCloud = pcl::PointCloud<pcl::PointXYZ>;

// PCL's kd-tree (FLANN) opens an OpenMP parallel region for every query, and libgomp ends each
// region with a futex wake, a system call, even on one thread: the 40 ICP iterations over 24k
// points made ~1M of them. The same exact search on nanoflann [Blanco & Rai 2014], behind PCL's
// search interface so that PCL's ICP uses it too (its statistical outlier removal keeps its own
// searcher private).
class NanoflannSearch final : public pcl::search::KdTree<pcl::PointXYZ> {
 public:
  NanoflannSearch() : pcl::search::KdTree<pcl::PointXYZ>(/*sorted=*/true) {}

  void setInputCloud(const PointCloudConstPtr& cloud,
                     const IndicesConstPtr& indices = IndicesConstPtr()) override {
    PLIANT_ASSERT(indices == nullptr, "NanoflannSearch: index subsets are not supported");
    input_ = cloud;
    indices_ = indices;
    adaptor_.cloud = cloud.get();
    index_ = std::make_unique<Index>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    index_->buildIndex();
  }

  int nearestKSearch(const pcl::PointXYZ& point, int k, pcl::Indices& k_indices,
                     std::vector<float>& k_sqr_distances) const override {
    const std::size_t n = std::min<std::size_t>(k > 0 ? k : 0, input_ ? input_->size() : 0);
    k_indices.clear();
    k_sqr_distances.clear();
    if (n == 0) return 0;
    std::vector<std::size_t> found(n);
    k_sqr_distances.resize(n);
    nanoflann::KNNResultSet<float, std::size_t> result(n);
    result.init(found.data(), k_sqr_distances.data());
    index_->findNeighbors(result, point.data, nanoflann::SearchParams());
    const std::size_t m = result.size();
    k_sqr_distances.resize(m);
    k_indices.assign(found.begin(), found.begin() + m);
    return static_cast<int>(m);
  }

  // Only k-nearest queries have callers (PCL's ICP, our normals and pairings).
  int radiusSearch(const pcl::PointXYZ&, double, pcl::Indices&, std::vector<float>&,
                   unsigned int = 0) const override {
    PLIANT_ASSERT(false, "NanoflannSearch: radius search has no caller and is not provided");
    return 0;
  }

 private:
  struct Adaptor {
    const PclCloud* cloud = nullptr;
    std::size_t kdtree_get_point_count() const { return cloud->size(); }
    float kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*cloud)[i].data[dim]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor>,
                                                    Adaptor, 3, std::size_t>;
  Adaptor adaptor_;
  std::unique_ptr<Index> index_;
};

PclCloud::Ptr ToPcl(const Cloud& cloud) {
  PclCloud::Ptr out(new PclCloud);
  out->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    (*out)[i] = pcl::PointXYZ(static_cast<float>(cloud[i].x()), static_cast<float>(cloud[i].y()),
                              static_cast<float>(cloud[i].z()));
  return out;
}

// Unit normals of `points` by PCA of their k nearest neighbours (the eigenvector of the smallest
// eigenvalue of the neighbourhood covariance; sign arbitrary, which point-to-plane ignores) and
// the surface variation lambda_0 / (lambda_0 + lambda_1 + lambda_2) [Pauly 2002]: ~0 on a smooth
// surface, ~0.1 and more where the neighbourhood straddles an edge.
void PcaNormals(const Cloud& points, const NanoflannSearch& tree, int k,
                std::vector<Vec3>* normals, std::vector<double>* variation) {
  normals->assign(points.size(), Vec3::UnitZ());
  variation->assign(points.size(), 1.0);
  std::vector<int> idx;
  std::vector<float> d2;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const pcl::PointXYZ q(points[i].x(), points[i].y(), points[i].z());
    if (tree.nearestKSearch(q, k, idx, d2) < 3) continue;
    Vec3 mean = Vec3::Zero();
    for (int j : idx) mean += points[j];
    mean /= idx.size();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int j : idx) cov += (points[j] - mean) * (points[j] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    (*normals)[i] = eig.eigenvectors().col(0);
    const double sum = eig.eigenvalues().sum();
    (*variation)[i] = sum > 0 ? eig.eigenvalues()(0) / sum : 1.0;
  }
}

// Least-squares plane (PCA) of `points`: unit normal n and offset d with n.x = d.
void FitPlane(const Cloud& points, Vec3* n, double* d) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : points) mean += p;
  mean /= points.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  *n = eig.eigenvectors().col(0);
  *d = n->dot(mean);
}

// PCL keeps the iteration count protected.
template <typename P>
struct CountingIcp : pcl::IterativeClosestPoint<P, P> {
  int iterations() const { return this->nr_iterations_; }
};

}  // namespace

Cloud ReadPlyWithPcl(const std::filesystem::path& file) {
  // Into a PCLPointCloud2 (PCL's PointXYZ conversion only accepts float x, y, z), then x, y, z
  // as float or double from PCL's own field table.
  pcl::PCLPointCloud2 blob;
  PLIANT_CHECK_INPUT(pcl::io::loadPLYFile(file.string(), blob) == 0,
                     (core::SourceLocation{file.string(), 0}), "PCL cannot read the PLY file");
  int offset[3] = {-1, -1, -1}, type[3] = {0, 0, 0};
  for (const pcl::PCLPointField& f : blob.fields)
    for (int a = 0; a < 3; ++a)
      if (f.name == std::string(1, "xyz"[a])) {
        offset[a] = static_cast<int>(f.offset);
        type[a] = f.datatype;
      }
  for (int a = 0; a < 3; ++a)
    PLIANT_CHECK_INPUT(offset[a] >= 0 && (type[a] == pcl::PCLPointField::FLOAT32 ||
                                          type[a] == pcl::PCLPointField::FLOAT64),
                       (core::SourceLocation{file.string(), 0}), "PCL found no float/double ",
                       "xyz"[a]);
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  Cloud out(n);
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const std::uint8_t* p = blob.data.data() + i * blob.point_step + offset[a];
      if (type[a] == pcl::PCLPointField::FLOAT32) {
        float v;
        std::memcpy(&v, p, 4);
        out[i][a] = v;
      } else {
        double v;
        std::memcpy(&v, p, 8);
        out[i][a] = v;
      }
    }
  return out;
}

Cloud TransformCloud(const Cloud& cloud, const Eigen::Isometry3d& X) {
  Cloud out;
  out.reserve(cloud.size());
  for (const Vec3& p : cloud) out.push_back(X * p);
  return out;
}

FilteredCloud FilterCloud(const Cloud& cloud, const Eigen::AlignedBox3d& region,
                          const std::optional<Support>& support, const CloudFilterOptions& o) {
  FilteredCloud result;
  result.input_points = static_cast<int>(cloud.size());

  // 1. Crop: the object's box grown by the margin. With a support, the box reaches down to
  // the plane's prior offset below it so that the table band is kept for the plane fit.
  Eigen::AlignedBox3d box(region.min() - Vec3::Constant(o.crop_margin),
                          region.max() + Vec3::Constant(o.crop_margin));
  Cloud cropped;
  for (const Vec3& p : cloud)
    if (box.contains(p)) cropped.push_back(p);
  result.cropped = static_cast<int>(cloud.size() - cropped.size());

  // 2. Support plane. RANSAC (SACMODEL_PERPENDICULAR_PLANE: normal within plane_prior_angle of
  // the prior's) on the points near the prior plane only, so that a parallel face of the object
  // (a cylinder's top) cannot win; the fit is accepted when it passes within plane_prior_offset
  // of the prior's point. The points within plane_keep_above of the plane (or below it) go.
  Cloud kept = cropped;
  if (support) {
    Vec3 n = support->normal.normalized();
    double offset = n.dot(support->point);  // plane: n.x = offset
    // The band around the prior plane, without the object's own box (grown by 2 mm): the
    // object's lowest points must not tilt the fit.
    const Eigen::AlignedBox3d object_box(region.min() - Vec3::Constant(0.002),
                                         region.max() + Vec3::Constant(0.002));
    Cloud band;
    for (const Vec3& p : cropped)
      if (std::abs(n.dot(p) - offset) <= o.plane_prior_offset + o.plane_distance &&
          !object_box.contains(p))
        band.push_back(p);
    if (band.size() >= 3) {
      PclCloud::Ptr pcl_band = ToPcl(band);
      pcl::SACSegmentation<pcl::PointXYZ> seg;
      seg.setOptimizeCoefficients(true);
      seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
      seg.setMethodType(pcl::SAC_RANSAC);
      seg.setAxis(Eigen::Vector3f(n.x(), n.y(), n.z()));
      seg.setEpsAngle(o.plane_prior_angle * M_PI / 180.0);
      seg.setDistanceThreshold(o.plane_distance);
      seg.setMaxIterations(1000);
      seg.setInputCloud(pcl_band);
      pcl::ModelCoefficients coefficients;
      pcl::PointIndices inliers;
      seg.segment(inliers, coefficients);
      if (coefficients.values.size() == 4 && !inliers.indices.empty()) {
        Vec3 fn(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
        double fd = -coefficients.values[3];  // a x + b y + c z + d = 0  ->  n.x = -d
        const double norm = fn.norm();
        fn /= norm;
        fd /= norm;
        // Refine: least squares on the points within plane_distance, twice (RANSAC's model is
        // only as good as its best minimal sample).
        for (int refine = 0; refine < 2; ++refine) {
          Cloud near;
          for (const Vec3& p : band)
            if (std::abs(fn.dot(p) - fd) <= o.plane_distance) near.push_back(p);
          if (near.size() < 3) break;
          FitPlane(near, &fn, &fd);
        }
        if (fn.dot(n) < 0) {
          fn = -fn;
          fd = -fd;
        }
        const double angle = std::acos(std::clamp(fn.dot(n), -1.0, 1.0)) * 180.0 / M_PI;
        if (angle <= o.plane_prior_angle && std::abs(fn.dot(support->point) - fd) <= o.plane_prior_offset) {
          Support fitted;
          fitted.normal = fn;
          fitted.point = support->point - (fn.dot(support->point) - fd) * fn;
          result.fitted_support = fitted;
          n = fn;
          offset = fd;
        }
      }
    }
    kept.clear();
    for (const Vec3& p : cropped)
      if (n.dot(p) - offset >= o.plane_keep_above) kept.push_back(p);
    result.support_points = static_cast<int>(cropped.size() - kept.size());
  }

  // 3. Statistical outlier removal: a point whose mean distance to its k neighbours exceeds the
  // mean of those distances by outlier_stddev standard deviations goes.
  Cloud inliers = kept;
  if (o.outlier_neighbours > 0 && static_cast<int>(kept.size()) > o.outlier_neighbours) {
    PclCloud::Ptr in = ToPcl(kept);
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(in);
    sor.setMeanK(o.outlier_neighbours);
    sor.setStddevMulThresh(o.outlier_stddev);
    pcl::Indices keep;
    sor.filter(keep);
    inliers.clear();
    for (int i : keep) inliers.push_back(kept[i]);
  }
  result.outliers = static_cast<int>(kept.size() - inliers.size());

  // 4. Voxel grid (centroid per occupied leaf).
  if (o.voxel > 0 && !inliers.empty()) {
    PclCloud::Ptr in = ToPcl(inliers);
    PclCloud out;
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(in);
    const float leaf = static_cast<float>(o.voxel);
    grid.setLeafSize(leaf, leaf, leaf);
    grid.filter(out);
    inliers.clear();
    for (const auto& p : out) inliers.emplace_back(p.x, p.y, p.z);
  }
  result.points = std::move(inliers);
  return result;
}

IcpResult AlignRigid(const Cloud& cloud, const Cloud& target, const IcpOptions& o) {
  IcpResult result;
  if (cloud.size() < 3 || target.size() < 3) return result;
  // Coordinates relative to the target's centroid c, so that float precision (PCL) and the
  // linearised rotation act about the object, not about a far-away world origin.
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : target) c += p;
  c /= target.size();
  const std::size_t stride =
      o.max_points > 0 ? (cloud.size() + o.max_points - 1) / o.max_points : 1;
  Cloud tgt(target.size()), src;
  for (std::size_t i = 0; i < target.size(); ++i) tgt[i] = target[i] - c;
  src.reserve(cloud.size() / stride + 1);
  for (std::size_t i = 0; i < cloud.size(); i += stride) src.push_back(cloud[i] - c);

  // Stage 1: PCL's point-to-point ICP (SVD per iteration) from the identity, with the given
  // correspondence distance and convergence criteria.
  PclCloud::Ptr tgt_pcl = ToPcl(tgt), src_pcl = ToPcl(src);
  CountingIcp<pcl::PointXYZ> icp;
  icp.setInputSource(src_pcl);
  icp.setInputTarget(tgt_pcl);
  icp.setSearchMethodTarget(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new NanoflannSearch));
  icp.setMaxCorrespondenceDistance(o.max_correspondence_distance);
  icp.setMaximumIterations(o.max_iterations);
  icp.setTransformationEpsilon(o.transformation_epsilon);
  icp.setEuclideanFitnessEpsilon(o.euclidean_fitness_epsilon);
  PclCloud aligned;
  icp.align(aligned);
  const bool pcl_converged = icp.hasConverged();
  result.iterations = icp.iterations();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // centred coordinates
  if (pcl_converged) {
    T.matrix() = icp.getFinalTransformation().cast<double>();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    T.linear() = svd.matrixU() * svd.matrixV().transpose();
  }

  // Stage 2: point-to-plane Gauss-Newton [Chen & Medioni 1992; Low 2004] on the target's PCA
  // tangent planes, with
  //  - target points whose neighbourhood straddles an edge left out (no reliable plane there;
  //    their pairs pull the cloud off the edges),
  //  - Huber weights on the residuals (scale from their MAD), and a correspondence distance that
  //    shrinks to 4x the RMS (not below 1 mm), so partial-view pairs do not bias the fit,
  //  - a weak Tikhonov prior towards the identity (the misregistration is small), which fixes
  //    the directions the shape does not observe (rotation about a cylinder's axis) instead of
  //    letting them drift; it is 1e-3 of the data's weight, so observed directions move ~1 %
  //    of the misregistration at most (0.03 deg of 3 deg on the box test).
  NanoflannSearch full_tree;
  full_tree.setInputCloud(tgt_pcl);
  std::vector<Vec3> normals;
  std::vector<double> variation;
  PcaNormals(tgt, full_tree, 12, &normals, &variation);
  constexpr double kMaxVariation = 0.02;
  Cloud planes_p;
  std::vector<Vec3> planes_n;
  for (std::size_t i = 0; i < tgt.size(); ++i)
    if (variation[i] <= kMaxVariation) {
      planes_p.push_back(tgt[i]);
      planes_n.push_back(normals[i]);
    }
  if (planes_p.size() < 3) return result;
  PclCloud::Ptr planes_pcl = ToPcl(planes_p);
  NanoflannSearch tree;
  tree.setInputCloud(planes_pcl);
  double L2 = 0;  // mean squared radius of the target: the rotation prior's length scale
  for (const Vec3& p : tgt) L2 += p.squaredNorm();
  L2 /= tgt.size();

  // Normal compatibility [as PCL's CorrespondenceRejectorSurfaceNormal]: a pair whose cloud-side
  // normal (PCA of 20 neighbours in the cloud) is more than 30 degrees from the target's plane
  // is dropped; this removes the pairs that match a point near an edge to the wrong face.
  std::vector<Vec3> src_normals;
  std::vector<double> src_variation;
  {
    NanoflannSearch src_tree;
    src_tree.setInputCloud(src_pcl);
    PcaNormals(src, src_tree, 20, &src_normals, &src_variation);
  }
  const double kMinNormalCos = std::cos(30.0 * M_PI / 180.0);
  double max_distance = o.max_correspondence_distance, scale = -1;
  bool converged = false;
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  std::vector<double> residuals;
  std::vector<Eigen::Isometry3d> history;
  for (int it = 0; it < o.max_iterations; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    residuals.clear();
    double weight = 0, sum2 = 0;
    for (std::size_t i = 0; i < src.size(); ++i) {
      const Vec3 q = T * src[i];
      if (tree.nearestKSearch(pcl::PointXYZ(q.x(), q.y(), q.z()), 1, idx, d2) < 1) continue;
      if (std::sqrt(d2[0]) > max_distance) continue;
      const Vec3& n = planes_n[idx[0]];
      if (std::abs(n.dot(T.linear() * src_normals[i])) < kMinNormalCos) continue;
      const double r = n.dot(q - planes_p[idx[0]]);
      residuals.push_back(std::abs(r));
      sum2 += r * r;
      const double w = (scale <= 0 || std::abs(r) <= 1.5 * scale) ? 1.0 : 1.5 * scale / std::abs(r);
      Eigen::Matrix<double, 6, 1> J;
      J << q.cross(n), n;  // d r / d(omega, v) for q -> q + omega x q + v
      H += w * J * J.transpose();
      g += w * J * r;
      weight += w;
    }
    if (residuals.size() < 6) break;
    // Prior: lambda |xi|^2 with xi the current transform's twist (rotation vector, translation).
    const double lambda = 1e-3 * weight;
    const Eigen::AngleAxisd aa(T.linear());
    Eigen::Matrix<double, 6, 1> xi;
    xi << aa.angle() * aa.axis(), T.translation();
    Eigen::Matrix<double, 6, 1> prior;
    prior << Vec3::Constant(lambda * L2), Vec3::Constant(lambda);
    H.diagonal() += prior;
    g += prior.cwiseProduct(xi);
    const Eigen::Matrix<double, 6, 1> delta = -H.ldlt().solve(g);
    Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
    const double angle = delta.head<3>().norm();
    if (angle > 0) D.linear() = Eigen::AngleAxisd(angle, delta.head<3>() / angle).toRotationMatrix();
    D.translation() = delta.tail<3>();
    T = D * T;
    ++result.iterations;
    const double rms = std::sqrt(sum2 / residuals.size());
    std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
    scale = 1.4826 * residuals[residuals.size() / 2];
    const double next = std::clamp(4 * rms, 0.001, o.max_correspondence_distance);
    // Converged: the step moves no point by more than 1 um (1e-3 of typical depth noise) and
    // the correspondence distance has settled; or the iteration has entered a 2-cycle (nearest
    // neighbours switching back and forth: T_k = T_{k-2} to 1 um), whose amplitude is the
    // last step, tens of micrometres at most.
    const double motion = angle * std::sqrt(L2) + delta.tail<3>().norm();
    history.push_back(T);
    bool settled = false;
    if (history.size() >= 3) {
      const Eigen::Isometry3d C = history[history.size() - 3].inverse() * T;
      settled = Eigen::AngleAxisd(C.linear()).angle() * std::sqrt(L2) + C.translation().norm() < 1e-6;
    }
    const bool small = motion < 1e-6;
    if (next < 0.9 * max_distance) {
      max_distance = next;
    } else if (small || settled) {
      converged = true;
      break;
    }
  }

  // Fitness: inliers within the (final) distance, RMS point-to-plane distance of the pairs.
  double sum2 = 0;
  int n_in = 0;
  for (const Vec3& s : src) {
    const Vec3 q = T * s;
    if (tree.nearestKSearch(pcl::PointXYZ(q.x(), q.y(), q.z()), 1, idx, d2) < 1) continue;
    if (std::sqrt(d2[0]) > std::max(max_distance, 0.001)) continue;
    const double r = planes_n[idx[0]].dot(q - planes_p[idx[0]]);
    sum2 += r * r;
    ++n_in;
  }
  result.rms = n_in > 0 ? std::sqrt(sum2 / n_in) : std::numeric_limits<double>::infinity();
  result.inlier_fraction = static_cast<double>(n_in) / src.size();
  // Back to world coordinates: x -> c + T (x - c).
  result.transform = Eigen::Translation3d(c) * T * Eigen::Translation3d(-c);
  result.converged = converged && result.rms <= o.max_rms && result.inlier_fraction >= 0.5;
  return result;
}

double EstimateNoise(const Cloud& cloud, const Cloud& surface_samples) {
  if (cloud.empty() || surface_samples.size() < 3) return 0;
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : surface_samples) c += p;
  c /= surface_samples.size();
  Cloud s(surface_samples.size());
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = surface_samples[i] - c;
  PclCloud::Ptr pts = ToPcl(s);
  NanoflannSearch tree;
  tree.setInputCloud(pts);
  // Signed distance of each cloud point to the plane fitted (PCA) to its 10 nearest samples.
  std::vector<double> d;
  d.reserve(cloud.size());
  std::vector<int> idx;
  std::vector<float> d2;
  for (const Vec3& p : cloud) {
    const Vec3 q = p - c;
    if (tree.nearestKSearch(pcl::PointXYZ(q.x(), q.y(), q.z()), 10, idx, d2) < 3) continue;
    Vec3 mean = Vec3::Zero();
    for (int j : idx) mean += s[j];
    mean /= idx.size();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int j : idx) cov += (s[j] - mean) * (s[j] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    d.push_back(eig.eigenvectors().col(0).dot(q - mean));
  }
  if (d.empty()) return 0;
  // sigma = 1.4826 median |d|: the standard deviation of zero-mean Gaussian noise, insensitive
  // to outliers. (PCA normals have no consistent sign, so the deviation is taken about zero.)
  for (double& x : d) x = std::abs(x);
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return 1.4826 * d[d.size() / 2];
}

}  // namespace pliant::calibration

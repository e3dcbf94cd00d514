// The error of eq. (4) of Ficuciello et al., "FEM-based Deformation Control for Dexterous
// Manipulation of 3D Soft Objects" (IROS 2018), between the visible vertices X_V of the
// simulated mesh and the segmented point cloud Y (both in metres, world frame):
//
//   e = 1/n_XV sum_{x in X_V} ||x - NN_Y(x)||^2  +  alpha/n_Y sum_{y in Y} ||y - NN_XV(y)||^2
//
// (m^2). NN_S(p) is the point of S nearest to p, found with nanoflann kd-trees [Blanco &
// Rai 2014]: the cloud's tree is built once (CloudTree), the vertices' per evaluation. The
// per-point distances are kept (residuals for display and for the diagnosis of what the model
// misses).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace pliant::calibration {

/// A kd-tree over a fixed set of points (the points are copied).
class PointTree {
 public:
  explicit PointTree(std::vector<Eigen::Vector3d> points);
  ~PointTree();
  PointTree(PointTree&&) noexcept;
  PointTree& operator=(PointTree&&) noexcept;
  /// Index of the nearest point and its squared distance (m^2). The tree must not be empty.
  int Nearest(const Eigen::Vector3d& query, double* squared_distance) const;
  const std::vector<Eigen::Vector3d>& points() const;
  bool empty() const;
  /// Unit normals of the points by PCA of their k nearest neighbours (the eigenvector of the
  /// smallest eigenvalue of the neighbourhood covariance; sign arbitrary).
  std::vector<Eigen::Vector3d> EstimateNormals(int k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct ChamferResult {
  double error = 0;     ///< e of eq. (4), m^2
  double term_x = 0;    ///< 1/n_XV sum ||x - NN_Y(x)||^2
  double term_y = 0;    ///< 1/n_Y sum ||y - NN_XV(y)||^2 (before alpha)
  int n_visible = 0;    ///< n_XV
  int n_cloud = 0;      ///< n_Y
  /// #V of the mesh: |x - NN_Y(x)| for the visible vertices, NaN for the others (m).
  std::vector<double> vertex_residual;
  /// #Y: |y - NN_XV(y)| (m).
  std::vector<double> cloud_residual;
};

/// Eq. (4) for mesh positions `x` (#V), `visible` (#V flags) and the cloud's tree. With no
/// visible vertex or an empty cloud, error is +infinity (the model explains nothing).
ChamferResult ChamferError(const std::vector<Eigen::Vector3d>& x, const std::vector<bool>& visible,
                           const PointTree& cloud, double alpha);

/// The same with two model point sets: `model_x` for the first term (the points the camera
/// must have seen) and `model_y` for NN_XV of the second (the points a cloud point may lie on;
/// a superset, e.g. without the grazing-angle cut). vertex_residual is over `model_x`.
/// `cloud_normals` (optional, #Y): the first term then uses the point-to-plane distance
/// |n_y . (x - y)| to the nearest cloud point y instead of |x - y|, which removes the bias of
/// the cloud's sampling (a noise-free cloud sampled every millimetre leaves |x - y| ~ 0.5 mm
/// everywhere, and its minimum is not at the true shape). `model_y_normals` (optional, one
/// per model_y point) does the same for the second term: |n_x . (y - x)| to the nearest x.
ChamferResult ChamferError(const std::vector<Eigen::Vector3d>& model_x,
                           const std::vector<Eigen::Vector3d>& model_y, const PointTree& cloud,
                           double alpha, const std::vector<Eigen::Vector3d>* cloud_normals = nullptr,
                           const std::vector<Eigen::Vector3d>* model_y_normals = nullptr);

}  // namespace pliant::calibration

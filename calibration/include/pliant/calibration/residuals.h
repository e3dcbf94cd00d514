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
#include <utility>
#include <vector>

#include "pliant/fem/tet_mesh.h"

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
  /// Every point within sqrt(squared_radius) of `query`: (index, squared distance), unsorted.
  void WithinRadius(const Eigen::Vector3d& query, double squared_radius,
                    std::vector<std::pair<std::size_t, double>>* found) const;
  const std::vector<Eigen::Vector3d>& points() const;
  bool empty() const;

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
ChamferResult ChamferError(const std::vector<Eigen::Vector3d>& model_x,
                           const std::vector<Eigen::Vector3d>& model_y, const PointTree& cloud,
                           double alpha);

/// Exact distances from points to a triangulated surface (m): the nearest point of the union
/// of the flagged triangles. A kd-tree holds points sampled on every triangle (its
/// k-subdivision, so every point of a triangle lies within r_max of a sample of it); a query
/// takes the nearest sample (distance d) and tests every triangle with a sample within
/// d + r_max, which contains the nearest triangle, so the answer is exact (checked against
/// brute force in residuals_test).
class SurfaceDistance {
 public:
  /// `x` (#V positions), `triangles` (#F), `use` (#F flags: the triangles that count).
  /// samples_per_edge = k >= 1.
  SurfaceDistance(const std::vector<Eigen::Vector3d>& x, const std::vector<fem::Triangle>& triangles,
                  const std::vector<bool>& use, int samples_per_edge = 4);
  ~SurfaceDistance();
  SurfaceDistance(SurfaceDistance&&) noexcept;
  SurfaceDistance& operator=(SurfaceDistance&&) noexcept;
  bool empty() const;
  int num_triangles() const;  ///< flagged triangles
  /// Squared distance (m^2) from q to the surface; `closest` (optional): the nearest point;
  /// `normal` (optional): the unit normal of the triangle it lies on (zero for a zero-area
  /// triangle). The surface must not be empty.
  double SquaredDistance(const Eigen::Vector3d& q, Eigen::Vector3d* closest = nullptr,
                         Eigen::Vector3d* normal = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The second term's distances for one fixed cloud to a surface that changes between calls (a
/// frame's simulated mesh during a calibration): exact, the values of SurfaceDistance, at a
/// fraction of its cost. The sweep runs over the triangles instead of the points: each flagged
/// triangle, inside the ball B(c, r) of its centroid c and largest corner distance r, collects
/// the cloud points within r + rho of c from the cloud's kd-tree (the caller's, the one of
/// eq. (4)'s first term), and lowers their running minimum. Every point within rho of a triangle lies in that ball, so a point whose
/// minimum is <= rho has met its nearest triangle: the minimum is exact, the same number as
/// SurfaceDistance's (the same ClosestPointOnTriangle on the same corners). The few points
/// farther than rho from every flagged triangle get a full SurfaceDistance query. rho follows
/// the data: 1.25 x the 95th percentile of the last call's distances, within [min_radius,
/// max_radius], so that almost every point is answered by the sweep and the balls stay small.
class CloudSurfaceDistance {
 public:
  /// The surface's triangles (indices into the positions of each call), the sweep radius's
  /// bounds (m, 0 < min_radius <= max_radius) and SurfaceDistance's samples_per_edge (for the
  /// full queries).
  CloudSurfaceDistance(std::vector<fem::Triangle> triangles, double min_radius,
                       double max_radius, int samples_per_edge = 4);
  ~CloudSurfaceDistance();
  CloudSurfaceDistance(CloudSurfaceDistance&&) noexcept;
  CloudSurfaceDistance& operator=(CloudSurfaceDistance&&) noexcept;
  /// Squared distances (m^2) from each point of `cloud` to the union of the `use`-flagged
  /// triangles at positions x; equal to SurfaceDistance(x, triangles, use).SquaredDistance.
  /// The cloud should be the same at every call (rho follows its last distances). At least
  /// one triangle must be flagged.
  void SquaredDistances(const std::vector<Eigen::Vector3d>& x, const std::vector<bool>& use,
                        const PointTree& cloud, std::vector<double>* d2);

  /// Counters since construction.
  struct Stats {
    long calls = 0;
    long swept = 0;       ///< point queries answered by the sweep
    long fallbacks = 0;   ///< point queries answered by a full SurfaceDistance query
    long pairs = 0;       ///< point-triangle distances computed by the sweep
    double radius = 0;    ///< rho of the last call (m)
  };
  const Stats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Nearest point of triangle (a, b, c) to p [Ericson, Real-Time Collision Detection, 5.1.5].
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// The model points of the first term with the planes of the model surface through each: the
/// unit normals of the facets that contain the point (one inside a facet, two on an edge,
/// every incident facet at a vertex).
struct SurfacePoints {
  std::vector<Eigen::Vector3d> points;   ///< #X (m)
  std::vector<int> normal_start{0};      ///< #X + 1 offsets into normals
  std::vector<Eigen::Vector3d> normals;  ///< unit facet normals
  int size() const { return static_cast<int>(points.size()); }
  /// Appends a point with its facet normals (none: its first-term distance is point to point).
  void Add(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& point_normals) {
    points.push_back(p);
    normals.insert(normals.end(), point_normals.begin(), point_normals.end());
    normal_start.push_back(static_cast<int>(normals.size()));
  }
};

/// Eq. (4) with each term measured to a surface instead of a point set (the default of
/// `pliant calibrate`, see docs/calibration.md):
///  - first term: for each model point x, the distance of its nearest cloud point y to the
///    model surface's planes through x: min over x's facet normals n of |n . (x - y)| (point
///    to plane along the model's own facets: zero when y lies on a facet through x, whatever
///    the cloud's sampling; at an edge or a vertex the facet y lies on counts);
///  - second term: the exact distance from each cloud point to `model_surface`.
/// A noise-free cloud of the model's own surface then gives e = 0 at the true shape (up to
/// cloud points on a facet not through x), which the point sets of the paper's literal
/// formula do not: their distances measure the sampling (~half the spacing) and their
/// minimum is not at the true shape. vertex_residual is over model_x.points, cloud_residual
/// the exact distances.
ChamferResult SurfaceChamferError(const SurfacePoints& model_x,
                                  const SurfaceDistance& model_surface, const PointTree& cloud,
                                  double alpha);

/// The same with the second term's distances from `distances` (to the `use`-flagged
/// triangles at positions x; no flagged triangle: e = +infinity).
ChamferResult SurfaceChamferError(const SurfacePoints& model_x, CloudSurfaceDistance& distances,
                                  const std::vector<Eigen::Vector3d>& x,
                                  const std::vector<bool>& use, const PointTree& cloud,
                                  double alpha);

}  // namespace pliant::calibration

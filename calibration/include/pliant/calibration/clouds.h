// Point-cloud processing for calibration, on PCL (the only translation unit that includes PCL
// headers is src/clouds_pcl.cc: they compile slowly).
//
//  - FilterCloud: crop to a box around the object, remove the support plane (RANSAC plane fit
//    seeded by the manifest's plane as a prior), remove outliers (statistical outlier removal),
//    optionally voxel-downsample.
//  - AlignRigid: ICP of a cloud onto target points (e.g. samples of the rest mesh's visible
//    surface), with a maximum correspondence distance, convergence criteria and a fitness
//    check; recovers a misregistration of a few mm and degrees.
//  - EstimateNoise: the depth-noise level seen in an aligned rest-frame cloud.
#pragma once

#include <Eigen/Geometry>
#include <optional>

#include "pliant/calibration/recording.h"

namespace pliant::calibration {

struct CloudFilterOptions {
  double crop_margin = 0.02;          ///< m added around the crop box on every side
  double plane_distance = 0.002;      ///< m, RANSAC inlier distance of the support plane
  double plane_prior_angle = 10.0;    ///< deg, largest angle between fitted and manifest normal
  double plane_prior_offset = 0.01;   ///< m, largest distance between fitted and manifest plane
  double plane_keep_above = 0.003;    ///< m: points closer than this to the plane are removed
  int outlier_neighbours = 20;        ///< statistical outlier removal: k
  double outlier_stddev = 2.0;        ///< ... and the multiple of the stddev of mean distances
  double voxel = 0.0;                 ///< m, voxel-grid leaf size; 0: no downsampling
};

struct FilteredCloud {
  Cloud points;                        ///< what is left: the object
  int input_points = 0;
  int cropped = 0;                     ///< removed by the crop box
  int support_points = 0;              ///< removed as the support plane
  int outliers = 0;                    ///< removed by the outlier filter
  std::optional<Support> fitted_support;  ///< the RANSAC plane, if one was found near the prior
};

/// `region`: the object's expected bounding box (e.g. the rest mesh's, world frame).
/// `support`: the manifest's plane (prior); none: no plane removal.
FilteredCloud FilterCloud(const Cloud& cloud, const Eigen::AlignedBox3d& region,
                          const std::optional<Support>& support,
                          const CloudFilterOptions& options = {});

struct IcpOptions {
  double max_correspondence_distance = 0.01;  ///< m
  int max_iterations = 100;
  double transformation_epsilon = 1e-10;
  double euclidean_fitness_epsilon = 1e-12;
  double max_rms = 0.005;  ///< m: a final RMS distance above this is a failed alignment
  /// A larger cloud is aligned on every k-th point (k = ceil(size / max_points)): the rigid fit
  /// is over-determined long before, and ICP's cost is linear in the points. 0: all points.
  int max_points = 10000;
};

struct IcpResult {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  ///< maps the cloud onto target
  double rms = 0;  ///< m, RMS point-to-plane distance of the final correspondences
  double inlier_fraction = 0;  ///< cloud points with a correspondence within the max distance
  int iterations = 0;
  bool converged = false;  ///< PCL converged and rms <= max_rms
};

/// Rigid X (transform) minimising the robust point-to-plane distances of X * cloud to the
/// target's PCA tangent planes [Chen & Medioni 1992; Low 2004], after a PCL point-to-point ICP
/// from the identity. Edge points of the target (surface variation > 0.02) and pairs whose
/// normals differ by > 30 deg are not used; Huber weights; the correspondence distance shrinks
/// to 4x the RMS (>= 1 mm); a weak prior towards the identity (1e-3 of the data weight) holds
/// the directions the shape cannot observe (rotation about a cylinder's axis). Never throws.
IcpResult AlignRigid(const Cloud& cloud, const Cloud& target, const IcpOptions& options = {});

/// Robust standard deviation (m) of the distances from `cloud` (aligned) to the surface that
/// `surface_samples` densely sample: sigma = 1.4826 median |d|, d the distance of each point to
/// the plane fitted (PCA) to its 10 nearest samples. This is the noise along the surface
/// normal (a depth camera's noise along the ray, projected), robust to outliers.
double EstimateNoise(const Cloud& cloud, const Cloud& surface_samples);

/// Uniform random points on the boundary of `mesh` (its tetrahedra's free faces), about one per
/// spacing^2 of area (m), seeded and deterministic. With `viewpoint` (world, m), only triangles
/// whose outward normal faces it (back-face culling: the visible part of a convex object; no
/// occlusion test). Throws core::InputError for a non-manifold mesh.
Cloud SampleSurface(const fem::TetMesh& mesh, double spacing,
                    const std::optional<Vec3>& viewpoint = std::nullopt, unsigned seed = 1);

/// `X * p` for every point.
Cloud TransformCloud(const Cloud& cloud, const Eigen::Isometry3d& X);

/// PCL's own PLY reader (pcl::io::loadPLYFile), for checking ReadPlyCloud against an
/// independent implementation. Throws core::InputError when PCL fails.
Cloud ReadPlyWithPcl(const std::filesystem::path& file);

}  // namespace pliant::calibration

// Which vertices of the simulated surface the camera could see, per frame: an ID render of the
// mesh's boundary (render::Renderer::RenderVisibility, OSMesa, the recording's pinhole
// intrinsics) from the camera pose X_WC. A vertex is visible when nothing is nearer at its
// pixel than its own depth minus a tolerance, or when one of its triangles covers a pixel
// next to it (renderer.h). The recording's pose is approximate: pass the pose corrected by the
// rigid alignment (the cloud moved onto the model by T: the camera moves by T too, X_WC' =
// T X_WC).
//
// A depth sensor returns nothing from surfaces seen at grazing incidence, and the renderer's
// neighbourhood rule counts silhouette vertices of back-facing triangles as visible: so a
// vertex also needs its (area-weighted) normal within `max_view_angle` of the ray to the
// camera centre.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "pliant/calibration/recording.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::calibration {

class VisibilityRenderer {
 public:
  /// `triangles`: the outward boundary of the mesh (fem::ExtractBoundary).
  VisibilityRenderer(const CameraInfo& camera, const Eigen::Isometry3d& X_WC,
                     std::vector<fem::Triangle> triangles, double depth_tolerance = 1e-3,
                     double max_view_angle_deg = 75.0);
  ~VisibilityRenderer();
  /// #V flags for mesh positions `x` (#V); vertices not on the boundary are never visible.
  std::vector<bool> Visible(const std::vector<Eigen::Vector3d>& x);
  /// Both: `strict` with the grazing-angle rule, `loose` without it (the renderer's own).
  void Visible(const std::vector<Eigen::Vector3d>& x, std::vector<bool>* strict,
               std::vector<bool>* loose);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Without a camera: the boundary vertices farther than `clearance` (m) from the support
/// plane (the object seen from everywhere but the table). Without a support: every boundary
/// vertex.
std::vector<bool> VisibleWithoutCamera(const std::vector<Eigen::Vector3d>& x,
                                       const std::vector<fem::Triangle>& triangles,
                                       const std::optional<Support>& support, double clearance);

}  // namespace pliant::calibration

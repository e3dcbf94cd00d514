#include "pliant/calibration/visibility.h"

#include <cmath>

#include "pliant/fem/mesh_topology.h"
#include "pliant/render/camera.h"
#include "pliant/render/renderer.h"
#include "pliant/render/scene.h"

namespace pliant::calibration {

struct VisibilityRenderer::Impl {
  render::Renderer renderer{render::RendererOptions{1}};
  std::optional<render::Camera> camera;
  std::vector<fem::Triangle> triangles;
  render::Triangles tri;
  render::VisibilityOptions options;
  render::Visibility visibility;  // reused: its image-sized buffers are not reallocated
  double cos_max = 0;
};

VisibilityRenderer::VisibilityRenderer(const CameraInfo& camera, const Eigen::Isometry3d& X_WC,
                                       std::vector<fem::Triangle> triangles,
                                       double depth_tolerance, double max_view_angle_deg)
    : impl_(std::make_unique<Impl>()) {
  impl_->cos_max = std::cos(max_view_angle_deg * M_PI / 180.0);
  render::Intrinsics k;
  k.fx = camera.fx;
  k.fy = camera.fy;
  k.cx = camera.cx;
  k.cy = camera.cy;
  k.width = camera.width;
  k.height = camera.height;
  impl_->camera.emplace(k, X_WC);
  impl_->triangles = std::move(triangles);
  impl_->tri.resize(static_cast<int>(impl_->triangles.size()), 3);
  for (int f = 0; f < impl_->tri.rows(); ++f)
    for (int c = 0; c < 3; ++c) impl_->tri(f, c) = impl_->triangles[f][c];
  impl_->options.depth_tolerance = depth_tolerance;
}

VisibilityRenderer::~VisibilityRenderer() = default;

std::vector<bool> VisibilityRenderer::Visible(const std::vector<Eigen::Vector3d>& x) {
  std::vector<bool> strict, loose;
  Visible(x, &strict, &loose);
  return strict;
}

void VisibilityRenderer::Visible(const std::vector<Eigen::Vector3d>& x, std::vector<bool>* strict,
                                 std::vector<bool>* loose) {
  render::Vertices v(static_cast<int>(x.size()), 3);
  for (int i = 0; i < v.rows(); ++i) v.row(i) = x[i].transpose();
  render::Scene scene;
  scene.surfaces.emplace_back(std::move(v), impl_->tri);
  impl_->renderer.RenderVisibility(scene, *impl_->camera, 0, impl_->options, &impl_->visibility);
  const render::Visibility& vis = impl_->visibility;
  std::vector<bool> used(x.size(), false);
  for (const auto& t : impl_->triangles)
    for (int i : t) used[i] = true;
  const std::vector<Eigen::Vector3d> normals = fem::VertexNormals(x, impl_->triangles);
  const Eigen::Vector3d eye = impl_->camera->X_WC().translation();
  strict->assign(x.size(), false);
  loose->assign(x.size(), false);
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!used[i] || !vis.vertices[i]) continue;
    (*loose)[i] = true;
    const Eigen::Vector3d ray = (eye - x[i]).normalized();
    (*strict)[i] = normals[i].dot(ray) >= impl_->cos_max;
  }
}

std::vector<bool> VisibleWithoutCamera(const std::vector<Eigen::Vector3d>& x,
                                       const std::vector<fem::Triangle>& triangles,
                                       const std::optional<Support>& support, double clearance) {
  std::vector<bool> out(x.size(), false);
  for (const auto& t : triangles)
    for (int i : t) out[i] = true;
  if (support) {
    const Eigen::Vector3d n = support->normal.normalized();
    for (std::size_t i = 0; i < x.size(); ++i)
      if (out[i] && n.dot(x[i] - support->point) <= clearance) out[i] = false;
  }
  return out;
}

}  // namespace pliant::calibration

#include "pliant/render/depth_cloud.h"

namespace pliant::render {

Vertices DepthToPoints(const DepthImage& depth, const Camera& camera, bool in_world, int stride) {
  PLIANT_CHECK_INPUT(depth.width == camera.width() && depth.height == camera.height() &&
                         depth.metres.size() == std::size_t(depth.width) * depth.height,
                     core::SourceLocation{}, "DepthToPoints: depth image is ", depth.width, "x",
                     depth.height, " but the camera is ", camera.width(), "x", camera.height());
  PLIANT_CHECK_INPUT(stride >= 1, core::SourceLocation{}, "DepthToPoints: stride = ", stride,
                     " must be >= 1");
  Eigen::Index count = 0;
  for (int j = 0; j < depth.height; j += stride) {
    for (int i = 0; i < depth.width; i += stride) count += depth.at(i, j) > 0.0f;
  }
  Vertices points(count, 3);
  const Eigen::Isometry3d X = in_world ? camera.X_WC() : Eigen::Isometry3d::Identity();
  Eigen::Index row = 0;
  for (int j = 0; j < depth.height; j += stride) {
    for (int i = 0; i < depth.width; i += stride) {
      const float z = depth.at(i, j);
      if (!(z > 0.0f)) continue;
      points.row(row++) = (X * camera.Unproject(Eigen::Vector2d(i, j), z)).transpose();
    }
  }
  return points;
}

}  // namespace pliant::render

// Depth image -> point cloud: what an RGB-D camera with these intrinsics and this pose would
// report, for synthetic recordings and for comparing a simulation with a real scan.
#pragma once

#include "pliant/render/camera.h"
#include "pliant/render/image.h"
#include "pliant/render/scene.h"

namespace pliant::render {

/// The 3D point of every pixel with depth > 0 (every `stride`-th pixel along u and v), as
/// p_C = Unproject((i, j), z) = ((i - cx) z / fx, (j - cy) z / fy, z), then, with `in_world`,
/// p_W = X_WC p_C. Rows are in pixel order (row-major). #points by 3, metres.
/// Throws core::InputError when the depth image is not camera.width() x camera.height() or
/// stride < 1.
Vertices DepthToPoints(const DepthImage& depth, const Camera& camera, bool in_world = true,
                       int stride = 1);

}  // namespace pliant::render

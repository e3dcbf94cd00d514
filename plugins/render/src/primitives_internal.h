// CPU geometry of the drawables, in float, ready to upload. Private to the renderer.
#pragma once

#include <cstdint>
#include <vector>

#include "pliant/render/scene.h"

namespace pliant::render::internal {

/// Interleaving-free arrays: positions and normals 3 floats per vertex, colours 3 floats per
/// vertex or empty (use a constant colour), scalars 1 float per vertex or empty.
struct CpuMesh {
  std::vector<float> positions;
  std::vector<float> normals;
  std::vector<float> colors;
  std::vector<float> scalars;
  std::vector<std::uint32_t> indices;  ///< 3 per triangle; empty for point clouds

  std::size_t vertex_count() const { return positions.size() / 3; }
  void AddVertex(const Eigen::Vector3d& p, const Eigen::Vector3d& n);
};

/// Unit sphere at the origin, by `subdivisions` rounds of icosahedron subdivision.
const CpuMesh& UnitSphere();
/// Arrow along +z from z = 0 to z = length (see Arrow in scene.h for the proportions).
CpuMesh ArrowAlongZ(double length, double shaft_radius);
/// Checkerboard square of the support plane in world coordinates, with per-vertex colours.
CpuMesh PlaneMesh(const SupportPlane& plane);
/// A surface's vertices, normals, triangles and (if coloured by a field) scalars.
CpuMesh SurfaceMesh(const TriangleSurface& surface);
/// A rigid mesh in its body frame.
CpuMesh RigidMesh(const TriangleMesh& mesh);
/// Points (and per-point colours if given) of a cloud.
CpuMesh CloudMesh(const PointCloud& cloud);

}  // namespace pliant::render::internal

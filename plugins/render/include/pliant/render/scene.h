// What the renderer draws: plain data, no GL state. Positions are in metres in the world frame
// W unless a member says otherwise (_B: body frame of a rigid mesh). Matrix shapes follow
// libigl: vertices are #V by 3 (one row per vertex), triangles #F by 3 (0-based vertex indices,
// counter-clockwise seen from outside, which sets the direction of the computed normals).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pliant/core/error.h"
#include "pliant/render/colormap.h"

namespace pliant::render {

using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3>;  ///< #V by 3, metres
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3>;    ///< #F by 3, vertex indices
using Colors = Eigen::Matrix<float, Eigen::Dynamic, 3>;     ///< #V by 3, RGB in [0, 1]

/// Smooth per-vertex unit normals: the area-weighted sum of the incident triangles' normals
/// (the sum of their unnormalised cross products). A vertex with no incident triangle of
/// nonzero area gets (0, 0, 1).
Vertices ComputeVertexNormals(const Vertices& vertices, const Triangles& triangles);

/// Throws core::InputError at `where` (message prefixed by `what`) unless every index of
/// `triangles` is in [0, vertex_count) and all vertices are finite.
void ValidateTriangles(const Vertices& vertices, const Triangles& triangles, const char* what,
                       const core::SourceLocation& where = {});

/// A scalar field shown through a colour map, one value per vertex (interpolated per pixel,
/// then mapped, so the colours between vertices are on the map).
struct ScalarColoring {
  Eigen::VectorXd values;  ///< #V
  ColorMap map = ColorMap::kViridis;
  ScalarRange range;  ///< automatic by default
  bool show_legend = true;
  std::string title;  ///< legend title, e.g. "|u| (mm)"; empty: none

  /// The range actually used: `range` if fixed, else [min, max] of `values`; a constant field
  /// gives [v - 0.5, v + 0.5] (so it maps to the middle of the map).
  std::pair<double, double> ResolvedRange() const;
};

/// A deformable triangle surface (e.g. the boundary of an FEM mesh). Topology is fixed at
/// construction; SetVertices moves it and recomputes the smooth normals.
class TriangleSurface {
 public:
  /// Throws core::InputError for out-of-range indices or non-finite vertices.
  TriangleSurface(Vertices vertices, Triangles triangles, Color color = Color(0.75f, 0.55f, 0.35f),
                  const core::SourceLocation& where = {});

  /// New positions (same vertex count; throws core::InputError otherwise).
  void SetVertices(const Vertices& vertices);
  /// Colours by `values` (#V; throws core::InputError on a size mismatch or a NaN).
  void SetScalarField(Eigen::VectorXd values, ColorMap map = ColorMap::kViridis,
                      ScalarRange range = {}, bool show_legend = true, std::string title = "");
  void ClearScalarField() { coloring_.reset(); }

  const Vertices& vertices() const { return vertices_; }
  const Vertices& normals() const { return normals_; }
  const Triangles& triangles() const { return triangles_; }
  const std::optional<ScalarColoring>& coloring() const { return coloring_; }
  int vertex_count() const { return int(vertices_.rows()); }
  int triangle_count() const { return int(triangles_.rows()); }

  Color color;  ///< used when there is no scalar field

 private:
  Vertices vertices_;
  Vertices normals_;
  Triangles triangles_;
  std::optional<ScalarColoring> coloring_;
};

/// Points drawn as squares of `point_size_px` pixels, unlit.
struct PointCloud {
  Vertices points;  ///< #P by 3, world frame
  Colors colors;    ///< #P by 3, or empty to use `color` for every point
  Color color = Color(0.1f, 0.4f, 0.9f);
  float point_size_px = 3.0f;
};

/// A marker (target, control point).
struct Sphere {
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double radius = 0.005;  ///< metres, > 0
  Color color = Color(0.9f, 0.15f, 0.15f);
};

/// An arrow from `tail_W` to `tail_W + vector_W`: a cylinder shaft and a cone head. The head
/// is min(6 shaft radii, 40% of the arrow) long and 2 shaft radii wide.
struct Arrow {
  Eigen::Vector3d tail_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d vector_W = Eigen::Vector3d::UnitZ() * 0.05;  ///< metres, nonzero
  double shaft_radius = 0.002;                                 ///< metres, > 0
  Color color = Color(0.95f, 0.75f, 0.1f);

  /// A force `force_W` (newtons) applied at `point_W`: the arrow ends at the point (its tip
  /// touches where the force acts) and is `metres_per_newton` * |force| long.
  static Arrow ForForce(const Eigen::Vector3d& point_W, const Eigen::Vector3d& force_W,
                        double metres_per_newton, double shaft_radius = 0.002,
                        Color color = Color(0.95f, 0.75f, 0.1f));
};

/// Rigid triangle mesh data in its body frame B (e.g. a hand link from a CAD file).
/// `normals` are per vertex (#V by 3, unit); a loader keeps sharp edges by duplicating vertices.
struct TriangleMesh {
  Vertices vertices_B;
  Triangles triangles;
  Vertices normals_B;
};

/// One placed copy of a rigid mesh: p_W = X_WB * p_B.
struct MeshInstance {
  std::shared_ptr<const TriangleMesh> mesh;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  Color color = Color(0.6f, 0.62f, 0.66f);
};

/// The rigid support (table): a square of side 2 * half_size centred at `point_W`, normal
/// `normal_W`, drawn as a checkerboard of `cell_size` squares (two colours) for scale.
struct SupportPlane {
  Eigen::Vector3d point_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();
  double half_size = 0.3;   ///< metres
  double cell_size = 0.05;  ///< metres
  Color color_a = Color(0.82f, 0.82f, 0.80f);
  Color color_b = Color(0.68f, 0.68f, 0.66f);
};

/// Everything drawn by one render. Lighting is fixed (see renderer.h).
struct Scene {
  Color background = Color(1.0f, 1.0f, 1.0f);
  std::vector<TriangleSurface> surfaces;
  std::vector<PointCloud> clouds;
  std::vector<Sphere> spheres;
  std::vector<Arrow> arrows;
  std::vector<MeshInstance> meshes;
  std::vector<SupportPlane> planes;
};

}  // namespace pliant::render

// Scene components that bring meshes in: MeshGmshLoader, MeshVTKLoader, MeshSurfaceLoader and
// the CylinderMesh generator. Each reads its parameters at Init (and Reinit) and publishes the
// mesh as output fields, which other components link to (`position="@loader.position"`).
//
// Output fields (SOFA's names): position (m), tetrahedra (positive, 0-based), triangles
// (counter-clockwise seen from outside), nodeTags (the file's node numbers, Gmsh only), and for
// the surface loader normals (unit, per vertex). A relative `filename` is resolved against the
// folder of the scene file that declares the component. Bad files throw core::InputError at
// the mesh file's line (see docs/meshes.md); bad fields at the scene's line.
#pragma once

#include <vector>

#include "pliant/core/component.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

using core::FieldKind;

/// The outputs every volume-mesh component publishes.
class VolumeMeshComponent : public core::Component {
 public:
  PLIANT_FIELD(int, elementOrder, 1, "",
               "1: linear tetrahedra as given; 2: promoted to quadratic 10-node ones (a node at "
               "each edge midpoint, numbered after the given nodes; the surface split in four)",
               .min = 1.0, .max = 2.0);
  PLIANT_FIELD(Vec3, rotation, Vec3::Zero(), "rad",
               "Rotation of the mesh as a rotation vector (axis times angle), applied first");
  PLIANT_FIELD(Vec3, translation, Vec3::Zero(), "m", "Translation of the mesh, applied second");
  PLIANT_FIELD(std::vector<Vec3>, position, {}, "m", "Output: rest positions of the nodes",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Tetra>, tetrahedra, {}, "",
               "Output: tetrahedra, 4 node indices each (0-based, positively oriented)",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Triangle>, triangles, {}, "",
               "Output: surface triangles, 3 node indices each, counter-clockwise from outside",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<int>, nodeTags, {}, "",
               "Output: the source's node number of each node (empty: index + 1)",
               .kind = FieldKind::kOutput);

  /// The mesh as loaded (valid after Init).
  const TetMesh& mesh() const { return mesh_; }

  void Reinit() override { Init(); }

 protected:
  void Publish(TetMesh mesh);
  TetMesh mesh_;
};

/// Shared by the two file loaders.
class VolumeMeshFileLoader : public VolumeMeshComponent {
 public:
  PLIANT_FIELD(std::string, filename, "", "", "Mesh file; relative to the scene file's folder",
               .required = true);
  PLIANT_FIELD(bool, fixOrientation, false, "",
               "Re-order inverted tetrahedra (listed in flippedTetrahedra) instead of refusing "
               "the file");
  PLIANT_FIELD(bool, dropUnusedNodes, false, "",
               "Remove nodes that no tetrahedron or triangle uses (nodeTags keep the file's "
               "numbers)");
  PLIANT_FIELD(std::vector<int>, flippedTetrahedra, {}, "",
               "Output: tetrahedra re-ordered because fixOrientation was set",
               .kind = FieldKind::kOutput);

  void Init() override;

 protected:
  virtual TetMesh Load(const std::filesystem::path& file, const MeshLoadOptions& options,
                       MeshLoadReport* report) const = 0;
};

/// Gmsh MSH 2.2 / 4.1, ASCII or binary.
class MeshGmshLoader final : public VolumeMeshFileLoader {
 protected:
  TetMesh Load(const std::filesystem::path& file, const MeshLoadOptions& options,
               MeshLoadReport* report) const override;
};

/// VTK legacy unstructured grid, ASCII.
class MeshVTKLoader final : public VolumeMeshFileLoader {
 protected:
  TetMesh Load(const std::filesystem::path& file, const MeshLoadOptions& options,
               MeshLoadReport* report) const override;
};

/// A solid cylinder meshed by Gmsh: axis +z, base at z = 0 centred on the origin.
class CylinderMesh final : public VolumeMeshComponent {
 public:
  PLIANT_FIELD(double, radius, 0.05, "m", "Cylinder radius", .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, height, 0.1, "m", "Cylinder height (along +z from z = 0)", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(double, elementSize, 0.01, "m", "Target edge length of the tetrahedra", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(bool, optimize, true, "", "Run Gmsh's tetrahedron optimiser (removes slivers)");

  void Init() override;
};

/// An axis-aligned box meshed by Gmsh, optionally refined around a point (where a tool presses).
class BoxMesh final : public VolumeMeshComponent {
 public:
  PLIANT_FIELD(Vec3, min, Vec3::Zero(), "m", "Lower corner");
  PLIANT_FIELD(Vec3, max, Vec3(0.1, 0.1, 0.1), "m", "Upper corner (above min on every axis)");
  PLIANT_FIELD(double, elementSize, 0.01, "m", "Target edge length away from refinePoint",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(bool, optimize, true, "", "Run Gmsh's tetrahedron optimiser (removes slivers)");
  PLIANT_FIELD(Vec3, refinePoint, Vec3::Zero(), "m", "Centre of the refined region");
  PLIANT_FIELD(double, refineSize, 0.0, "m",
               "Edge length near refinePoint (0: no refinement; at most elementSize)", .min = 0.0);
  PLIANT_FIELD(double, refineRadius, 0.0, "m", "Radius of the region meshed at refineSize",
               .min = 0.0);
  PLIANT_FIELD(double, growth, 0.3, "", "Growth of the edge length beyond it (m per m)",
               .min = 0.0, .min_open = true);

  void Init() override;
};

/// A triangle surface (STL, OBJ, PLY, ...) through assimp, for display and collision.
class MeshSurfaceLoader final : public core::Component {
 public:
  PLIANT_FIELD(std::string, filename, "", "", "Surface file; relative to the scene file's folder",
               .required = true);
  PLIANT_FIELD(double, weldTolerance, 0.0, "m",
               "Vertices closer than this are merged (0: exact duplicates only)", .min = 0.0);
  PLIANT_FIELD(std::vector<Vec3>, position, {}, "m", "Output: vertices",
               .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Triangle>, triangles, {}, "",
               "Output: triangles, 3 vertex indices each (0-based)", .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<Vec3>, normals, {}, "", "Output: unit vertex normals (angle-weighted)",
               .kind = FieldKind::kOutput);

  void Init() override;
  void Reinit() override { Init(); }
  const SurfaceMesh& surface() const { return surface_; }

 private:
  SurfaceMesh surface_;
};

}  // namespace pliant::fem

// Tetrahedral meshes of a solid circular cylinder and of a box (refined around a point), made by the Gmsh library (libgmsh, OpenCASCADE
// kernel, Frontal-Delaunay surfaces and Delaunay volume, one thread so the result is the same on
// every run), and the one guarded entry point to the Gmsh library in Pliant.
#pragma once

#include <functional>

#include "pliant/core/error.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

struct CylinderMeshSpec {
  double radius = 0.05;        ///< (m), > 0
  double height = 0.1;         ///< (m), > 0
  double element_size = 0.01;  ///< target edge length (m), > 0; Gmsh's MeshSizeMin = Max = this
  bool optimize = true;        ///< Gmsh's tetrahedron optimiser (Mesh.Optimize), removes slivers
};

/// The cylinder with its axis along +z, the base disk at z = 0 centred on the origin and the top
/// at z = height. Tetrahedra positively oriented; `triangles` is the boundary extracted from them
/// (counter-clockwise seen from outside); `node_tags` are Gmsh's node tags. Deterministic: the
/// same spec gives the same mesh, bit for bit, within one build of Gmsh.
///
/// Bad values (non-positive sizes, or element_size so small that the mesh would exceed about
/// 2 million tetrahedra) throw core::InputError at `where`.
TetMesh MakeCylinderMesh(const CylinderMeshSpec& spec, const core::SourceLocation& where = {});

struct BoxMeshSpec {
  Vec3 min = Vec3::Zero();                 ///< (m)
  Vec3 max = Vec3(0.1, 0.1, 0.1);          ///< (m), > min on every axis
  double element_size = 0.01;              ///< target edge length away from refine_point (m)
  bool optimize = true;                    ///< Gmsh's tetrahedron optimiser
  /// Refinement around a point (a contact): edges of refine_size within refine_radius of
  /// refine_point, growing by `growth` metres per metre beyond, up to element_size. Off when
  /// refine_size is 0.
  Vec3 refine_point = Vec3::Zero();
  double refine_size = 0;                  ///< (m), <= element_size
  double refine_radius = 0;                ///< (m)
  double growth = 0.3;                     ///< size gradient (m/m), > 0
};

/// An axis-aligned box [min, max], by the same Gmsh path as the cylinder (deterministic,
/// positive tetrahedra, boundary in `triangles`). Bad sizes, or sizes that would exceed about
/// 2 million tetrahedra, throw core::InputError at `where`.
TetMesh MakeBoxMesh(const BoxMeshSpec& spec, const core::SourceLocation& where = {});

/// Runs `fn` with the Gmsh library initialised (once per process, configuration files not read,
/// terminal output off; finalised at exit) and a process-wide lock held: the Gmsh API keeps global
/// state and is not thread-safe. All of Pliant's Gmsh calls go through here; `fn` must leave no
/// model behind (gmsh::model::remove). An exception from Gmsh is rethrown as std::runtime_error.
void RunWithGmsh(const std::function<void()>& fn);

}  // namespace pliant::fem

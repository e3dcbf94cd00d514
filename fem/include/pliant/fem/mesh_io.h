// Mesh loaders and writers: Gmsh MSH 2.2 / 4.1 (ASCII and binary), VTK legacy unstructured grids
// (ASCII, versions 1.0 to 4.2 and 5.1) into a TetMesh; STL / OBJ / PLY / ... surfaces through
// assimp into a SurfaceMesh for display and collision. See docs/meshes.md.
//
// Conventions (the same for every loader):
//  - Lengths are whatever the file holds; Pliant expects metres (m). Nothing is rescaled.
//  - Tetrahedra are positively oriented: det[p1 - p0, p2 - p0, p3 - p0] > 0 (Gmsh and VTK agree).
//    An inverted tetrahedron is an error naming the element unless
//    `MeshLoadOptions::orientation == TetOrientation::kFix`, which swaps its vertices 1 and 2 and
//    lists it in `MeshLoadReport::flipped_tetrahedra`. A degenerate tetrahedron (repeated vertex or
//    |volume| below `degenerate_ratio` times the volume of the regular tetrahedron on its longest
//    edge) is always an error: no vertex order fixes it.
//  - Surface triangles that lie on the boundary of the tetrahedra are re-ordered to be
//    counter-clockwise seen from outside (the TetMesh contract); the others are kept as given.
//  - Gmsh node tags are kept in `TetMesh::node_tags` (so scenes can refer to the file's numbers;
//    see NodeTagMap). VTK has no tags: `node_tags` stays empty (tag = index + 1 implied).
//  - Only linear elements are read: Gmsh types 4 (tetrahedron) and 2 (triangle), VTK cell types 10
//    and 5. Points and lines are skipped; any other element (quadratic, hexahedra, prisms, ...) is
//    an error rather than being silently dropped.
//
// Every malformed file throws core::InputError `file:line: error: what` (missing section, bad
// count, unknown node tag, non-numeric value, unsupported version, bad element). For binary files
// the line is the one an editor shows for the offending byte.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "pliant/core/error.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

/// What a loader does with a tetrahedron whose signed volume is negative.
enum class TetOrientation {
  kReject,  ///< throw InputError naming the element (default)
  kFix,     ///< swap vertices 1 and 2 and record the tetrahedron in the report
};

/// What a loader does with nodes that no tetrahedron or triangle uses.
enum class UnusedNodes {
  kKeep,  ///< keep them (default: indices match the file's node order)
  kDrop,  ///< remove them; node_tags still map file tags to the new indices
};

struct MeshLoadOptions {
  TetOrientation orientation = TetOrientation::kReject;
  UnusedNodes unused_nodes = UnusedNodes::kKeep;
  /// A tetrahedron is degenerate when |V| < degenerate_ratio * L^3 / (6 sqrt 2), L its longest
  /// edge (the right-hand side is the volume of the regular tetrahedron of edge L). 1e-10 sits far
  /// above round-off (~1e-16) and far below any sliver a mesher emits (mean ratio ~1e-3).
  double degenerate_ratio = 1e-10;
};

/// What a loader did besides parsing, so that nothing is changed silently.
struct MeshLoadReport {
  std::string format;                   ///< e.g. "msh 2.2 ascii", "msh 4.1 binary", "vtk 5.1"
  std::vector<int> flipped_tetrahedra;  ///< tetrahedron indices re-oriented (TetOrientation::kFix)
  std::vector<int> reoriented_triangles;  ///< triangle indices whose order was reversed to face out
  int dropped_nodes = 0;                  ///< nodes removed (UnusedNodes::kDrop)
  int skipped_elements = 0;               ///< points and lines ignored
};

/// Gmsh MSH 2.2 or 4.1, ASCII or binary (little-endian, data-size 8). Reads the $Nodes and
/// $Elements sections; $PhysicalNames, $Entities and any other section are skipped.
TetMesh LoadGmshMesh(const std::filesystem::path& file, const MeshLoadOptions& options = {},
                     MeshLoadReport* report = nullptr);
/// As LoadGmshMesh, from the file's contents; `source_name` is the file name used in errors.
TetMesh ParseGmshMesh(std::string_view contents, const std::string& source_name,
                      const MeshLoadOptions& options = {}, MeshLoadReport* report = nullptr);

/// VTK legacy `DATASET UNSTRUCTURED_GRID`, ASCII, file versions 1.0 to 4.2 and 5.1 (the 5.1
/// OFFSETS/CONNECTIVITY layout included). POINT_DATA / CELL_DATA and later sections are ignored.
TetMesh LoadVtkMesh(const std::filesystem::path& file, const MeshLoadOptions& options = {},
                    MeshLoadReport* report = nullptr);
TetMesh ParseVtkMesh(std::string_view contents, const std::string& source_name,
                     const MeshLoadOptions& options = {}, MeshLoadReport* report = nullptr);

/// Chooses the loader from the extension: `.msh` Gmsh, `.vtk` VTK; anything else is an InputError.
TetMesh LoadTetMesh(const std::filesystem::path& file, const MeshLoadOptions& options = {},
                    MeshLoadReport* report = nullptr);

enum class GmshFormat { kMsh22Ascii, kMsh41Ascii };

/// Writes points (all 17 significant digits), tetrahedra (type 4) and triangles (type 2); node
/// tags from `mesh.node_tags` (or 1..#V). Loading the file gives back the same mesh exactly.
void WriteGmshMesh(const TetMesh& mesh, const std::filesystem::path& file,
                   GmshFormat format = GmshFormat::kMsh22Ascii);
/// Writes a VTK legacy 4.2 ASCII unstructured grid with tetrahedra and triangles.
void WriteVtkMesh(const TetMesh& mesh, const std::filesystem::path& file);

/// Maps the file's node tags to point indices. Built from TetMesh::node_tags (empty: 1..#V).
class NodeTagMap {
 public:
  explicit NodeTagMap(const TetMesh& mesh);
  /// Index of `tag`, or -1 when the mesh has no node with that tag.
  int Find(long tag) const;
  /// Index of `tag`; throws InputError at `where` ("unknown node tag 57") when there is none.
  int At(long tag, const core::SourceLocation& where = {}) const;
  int size() const { return static_cast<int>(index_.size()); }

 private:
  std::unordered_map<long, int> index_;
};

/// A triangle surface for display and collision: #V vertices (file units, m expected), #F
/// triangles counter-clockwise seen from outside as the file gives them, #V unit vertex normals
/// (angle-weighted average of the incident face normals; zero for a vertex on no triangle).
struct SurfaceMesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;
  std::vector<Vec3> normals;
  int removed_triangles = 0;  ///< collapsed (zero-area or repeated-vertex) triangles dropped
};

struct SurfaceLoadOptions {
  /// Vertices closer than this (file units) are merged, so that STL's per-face vertex copies
  /// become one vertex and the surface is connected. 0 merges exact duplicates only.
  double weld_tolerance = 0.0;
};

/// Any format assimp reads (STL ASCII and binary, OBJ, PLY, OFF, ...). All meshes of the file
/// are merged with their node transforms applied; polygons are triangulated; degenerate
/// (zero-area or repeated-vertex) triangles are removed. Errors: file missing, assimp's parse
/// error, no triangles.
SurfaceMesh LoadSurfaceMesh(const std::filesystem::path& file,
                            const SurfaceLoadOptions& options = {});

}  // namespace pliant::fem

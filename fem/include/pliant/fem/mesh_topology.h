// Topology and geometry of a tetrahedral mesh: the boundary surface extracted from the
// tetrahedra with outward normals, vertex normals, boundary vertices, tetrahedron volumes and
// quality. Free functions over TetMesh; nothing is cached.
//
// Orientation convention: a tetrahedron (v0, v1, v2, v3) is positive when
//   det[p1 - p0, p2 - p0, p3 - p0] = 6 V > 0,
// and its four faces seen from outside counter-clockwise are
//   (v1, v2, v3), (v0, v3, v2), (v0, v1, v3), (v0, v2, v1)    (face i is opposite vertex i).
// So the boundary of a mesh of positive tetrahedra comes out counter-clockwise from outside and
// the right-hand normal (p1 - p0) x (p2 - p0) of each boundary triangle points out of the solid.
#pragma once

#include <array>
#include <vector>

#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

/// Face `i` (opposite vertex i) of `tet`, counter-clockwise seen from outside when tet is positive.
Triangle TetFace(const Tetra& tet, int i);

/// The faces that belong to exactly one tetrahedron.
struct BoundarySurface {
  std::vector<Triangle> triangles;  ///< #F, counter-clockwise seen from outside (if tets positive)
  std::vector<int> tetrahedron;     ///< #F, the tetrahedron each face belongs to
  std::vector<int> face;            ///< #F, which face (0..3, opposite that vertex) of it
};

/// Extracts the boundary, ordered by tetrahedron index then face index (deterministic). Throws
/// core::InputError (no location) when the tetrahedra do not form a manifold: a face shared by
/// more than two tetrahedra, or two tetrahedra that share a face with the same orientation (one
/// of them inverted, or the mesh folds over itself); the message names the tetrahedra.
BoundarySurface ExtractBoundary(const TetMesh& mesh);

/// The outward surface as triangles whose vertices are all the surface nodes: for a quadratic
/// mesh, its triangles (the boundary split along the mid-edge nodes, QuadraticTetMesh); for a
/// linear one, ExtractBoundary's.
std::vector<Triangle> SurfaceTriangles(const TetMesh& mesh);

/// Sorted, unique indices of the vertices used by `triangles`.
std::vector<int> BoundaryVertices(const std::vector<Triangle>& triangles);

/// #F unit normals (p1 - p0) x (p2 - p0) / |.|; zero for a zero-area triangle.
std::vector<Vec3> FaceNormals(const std::vector<Vec3>& points,
                              const std::vector<Triangle>& triangles);

/// #V unit vertex normals: the incident face normals weighted by the triangle's angle at the
/// vertex [Thürmer & Wüthrich 1998], which does not depend on how a face is split into triangles.
/// Zero for a vertex on no triangle.
std::vector<Vec3> VertexNormals(const std::vector<Vec3>& points,
                                const std::vector<Triangle>& triangles);

/// Signed volume det[p1 - p0, p2 - p0, p3 - p0] / 6 (m^3): positive for a positive tetrahedron.
double SignedVolume(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3);
double SignedVolume(const TetMesh& mesh, int tet);
/// #T signed volumes (m^3).
std::vector<double> TetVolumes(const TetMesh& mesh);

/// Mean-ratio quality 12 (3 |V|)^(2/3) / sum of the six squared edge lengths, signed like V:
/// 1 for the regular tetrahedron, -> 0 for a flat one, negative for an inverted one. Invariant
/// to translation, rotation and scale [Liu & Joe 1994].
double TetQuality(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3);
double TetQuality(const TetMesh& mesh, int tet);

struct MeshQualityStats {
  int num_tetrahedra = 0;
  int num_inverted = 0;       ///< signed volume < 0
  double total_volume = 0.0;  ///< sum of signed volumes (m^3)
  double min_volume = 0.0;    ///< (m^3)
  double max_volume = 0.0;    ///< (m^3)
  double min_quality = 0.0;   ///< mean ratio, see TetQuality
  double mean_quality = 0.0;
  int worst_tetrahedron = -1;  ///< index of the tetrahedron with min_quality
};
MeshQualityStats ComputeQualityStats(const TetMesh& mesh);

}  // namespace pliant::fem

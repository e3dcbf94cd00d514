// Uniform refinement of a tetrahedral mesh: every tetrahedron split into eight ("red"
// refinement [Bey 1995]): four corner tetrahedra, similar to the parent, and the inner
// octahedron cut along its shortest diagonal into four. The vertices keep their indices (the
// edge midpoints come after them), so whatever refers to a vertex by index (a load, a marker,
// a fixed node) refers to the same point of the refined mesh. Linear tetrahedra converge as
// O(h) in energy and lock in bending and near incompressibility on coarse meshes: refining a
// handed-over mesh is how a fit on it stays a fit of the material, not of the discretisation.
#pragma once

#include "pliant/fem/tet_mesh.h"

namespace pliant::fem {

/// `mesh` refined `levels` times (levels >= 0; 8^levels tetrahedra per tetrahedron). The
/// tetrahedra are positive when the input's are; the surface triangles given by the source (if
/// any) are split in four along the same midpoints; node tags (if any) continue after the
/// largest one.
TetMesh SubdivideTetMesh(const TetMesh& mesh, int levels = 1);

/// `mesh` (linear) promoted to quadratic 10-node tetrahedra: the same tetrahedra as corners,
/// a node at the midpoint of every edge (straight edges), numbered after the vertices exactly as
/// SubdivideTetMesh(mesh, 1) numbers its midpoints, listed in `edge_nodes`. The triangles are
/// the boundary of the tetrahedra (ExtractBoundary; the source's triangles are dropped), each
/// split in four along its mid-edge nodes, so that every surface node is a triangle vertex: the
/// surface that drawing, contact, visibility and loads see. Node tags continue after the
/// largest one. Throws core::InputError for a quadratic mesh or a non-manifold one.
/// Quadratic tetrahedra converge as O(h^2) in energy and do not lock in bending or near
/// incompressibility the way linear ones do [Zienkiewicz & Taylor, vol. 1, ch. 8].
TetMesh QuadraticTetMesh(const TetMesh& mesh);

}  // namespace pliant::fem

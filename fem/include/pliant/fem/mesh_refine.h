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

}  // namespace pliant::fem

// Loads rigid triangle meshes (hand links, fixtures) through assimp: STL, OBJ, PLY, DAE, glTF...
#pragma once

#include <string>

#include "pliant/render/scene.h"

namespace pliant::render {

/// All meshes of the file, with their node transforms applied, merged into one TriangleMesh in
/// the file's frame; coordinates are multiplied by `scale` (1 if the file is in metres, 0.001 for
/// millimetre CAD exports). Polygons are triangulated, duplicate vertices merged where their
/// normals agree (so sharp edges stay sharp), and missing normals computed per face.
/// Throws core::InputError naming the file if it cannot be read or has no triangles.
TriangleMesh LoadTriangleMesh(const std::string& path, double scale = 1.0);

}  // namespace pliant::render

// Minimal STL reader (binary and ASCII): the vertices only, for the default fingertip point.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace pliant::hand::internal {

/// All triangle corners of an STL file (3 per facet, duplicates kept), in file units.
/// Throws pliant::core::InputError naming the file when it cannot be read or is malformed.
std::vector<Eigen::Vector3d> ReadStlVertices(const std::string& path);

}  // namespace pliant::hand::internal

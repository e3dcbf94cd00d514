// Surface meshes (STL, OBJ, PLY, ...) through assimp, welded and with our own vertex normals.
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <map>
#include <numeric>
#include <unordered_map>

#include "mesh_io_internal.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

void Collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent,
             std::vector<Vec3>* vertices, std::vector<Triangle>* triangles) {
  const aiMatrix4x4 transform = parent * node->mTransformation;
  for (unsigned m = 0; m < node->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
    const int base = static_cast<int>(vertices->size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = transform * mesh->mVertices[v];
      vertices->emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines left by triangulation
      triangles->push_back({base + static_cast<int>(face.mIndices[0]),
                            base + static_cast<int>(face.mIndices[1]),
                            base + static_cast<int>(face.mIndices[2])});
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) {
    Collect(scene, node->mChildren[c], transform, vertices, triangles);
  }
}

// Merges vertices closer than `tol` (exact duplicates when tol == 0). Grid hashing with cell
// size tol: candidates are in the 27 neighbouring cells. Keeps the first vertex of each cluster,
// in input order, so the result is deterministic.
std::vector<int> Weld(const std::vector<Vec3>& v, double tol, std::vector<Vec3>* out) {
  std::vector<int> remap(v.size());
  if (tol <= 0.0) {
    std::map<std::array<double, 3>, int> seen;
    for (size_t i = 0; i < v.size(); ++i) {
      const auto [it, inserted] =
          seen.try_emplace({v[i].x(), v[i].y(), v[i].z()}, static_cast<int>(out->size()));
      if (inserted) out->push_back(v[i]);
      remap[i] = it->second;
    }
    return remap;
  }
  struct CellHash {
    size_t operator()(const std::array<long long, 3>& k) const {
      return static_cast<size_t>(k[0] * 73856093LL ^ k[1] * 19349663LL ^ k[2] * 83492791LL);
    }
  };
  std::unordered_map<std::array<long long, 3>, std::vector<int>, CellHash> grid;
  for (size_t i = 0; i < v.size(); ++i) {
    const std::array<long long, 3> cell = {static_cast<long long>(std::floor(v[i].x() / tol)),
                                           static_cast<long long>(std::floor(v[i].y() / tol)),
                                           static_cast<long long>(std::floor(v[i].z() / tol))};
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx) {
      for (int dy = -1; dy <= 1 && found < 0; ++dy) {
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          const auto it = grid.find({cell[0] + dx, cell[1] + dy, cell[2] + dz});
          if (it == grid.end()) continue;
          for (int j : it->second) {
            if (((*out)[j] - v[i]).norm() <= tol) {
              found = j;
              break;
            }
          }
        }
      }
    }
    if (found < 0) {
      found = static_cast<int>(out->size());
      out->push_back(v[i]);
      grid[cell].push_back(found);
    }
    remap[i] = found;
  }
  return remap;
}

}  // namespace

SurfaceMesh LoadSurfaceMesh(const std::filesystem::path& file, const SurfaceLoadOptions& options) {
  const core::SourceLocation where{file.string(), 0};
  PLIANT_CHECK_INPUT(std::filesystem::is_regular_file(file), where,
                     "cannot open surface mesh file: no such file");
  PLIANT_CHECK_INPUT(options.weld_tolerance >= 0.0, where,
                     "weld_tolerance = ", options.weld_tolerance, " must be >= 0");
  Assimp::Importer importer;
  // We weld and compute normals ourselves: assimp's JoinIdenticalVertices also compares
  // normals, which keeps STL's per-face copies apart.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene =
      importer.ReadFile(file.string(), aiProcess_Triangulate | aiProcess_SortByPType |
                                           aiProcess_JoinIdenticalVertices);
  PLIANT_CHECK_INPUT(scene != nullptr && scene->mRootNode != nullptr, where,
                     "cannot read surface mesh: ", importer.GetErrorString());
  std::vector<Vec3> raw;
  std::vector<Triangle> raw_triangles;
  Collect(scene, scene->mRootNode, aiMatrix4x4(), &raw, &raw_triangles);

  SurfaceMesh out;
  const std::vector<int> remap = Weld(raw, options.weld_tolerance, &out.vertices);
  for (const Triangle& t : raw_triangles) {
    const Triangle w = {remap[t[0]], remap[t[1]], remap[t[2]]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) {
      ++out.removed_triangles;
      continue;
    }
    const Vec3 n =
        (out.vertices[w[1]] - out.vertices[w[0]]).cross(out.vertices[w[2]] - out.vertices[w[0]]);
    if (n.squaredNorm() == 0.0) {
      ++out.removed_triangles;
      continue;
    }
    out.triangles.push_back(w);
  }
  PLIANT_CHECK_INPUT(!out.triangles.empty(), where, "the surface mesh has no triangles");
  for (const Vec3& p : out.vertices) {
    PLIANT_CHECK_INPUT(p.allFinite(), where, "the surface mesh has a non-finite vertex");
  }
  out.normals = VertexNormals(out.vertices, out.triangles);
  return out;
}

}  // namespace pliant::fem

#include "pliant/render/mesh_loader.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cmath>
#include <memory>

namespace pliant::render {

TriangleMesh LoadTriangleMesh(const std::string& path, double scale) {
  const core::SourceLocation where{path, 0};
  PLIANT_CHECK_INPUT(std::isfinite(scale) && scale > 0.0, where, "mesh scale = ", scale,
                     " must be positive");
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_GenNormals | aiProcess_PreTransformVertices |
                         aiProcess_SortByPType;
  std::unique_ptr<const aiScene, decltype(&aiReleaseImport)> scene(
      aiImportFile(path.c_str(), flags), &aiReleaseImport);
  PLIANT_CHECK_INPUT(scene != nullptr, where, "cannot load mesh: ", aiGetErrorString());
  std::size_t vertex_total = 0, triangle_total = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    vertex_total += mesh->mNumVertices;
    for (unsigned f = 0; f < mesh->mNumFaces; ++f)
      triangle_total += mesh->mFaces[f].mNumIndices == 3;
  }
  PLIANT_CHECK_INPUT(triangle_total > 0, where, "mesh file has no triangles");
  TriangleMesh out;
  out.vertices_B.resize(Eigen::Index(vertex_total), 3);
  out.normals_B.resize(Eigen::Index(vertex_total), 3);
  out.triangles.resize(Eigen::Index(triangle_total), 3);
  Eigen::Index v0 = 0, t = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      out.vertices_B.row(v0 + v) = scale * Eigen::RowVector3d(p.x, p.y, p.z);
      Eigen::RowVector3d n(0, 0, 1);
      if (mesh->mNormals) {
        const aiVector3D& q = mesh->mNormals[v];
        n = Eigen::RowVector3d(q.x, q.y, q.z);
        const double length = n.norm();
        n = (length > 0 && std::isfinite(length)) ? Eigen::RowVector3d(n / length)
                                                  : Eigen::RowVector3d(0, 0, 1);
      }
      out.normals_B.row(v0 + v) = n;
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k) out.triangles(t, k) = int(v0 + face.mIndices[k]);
      ++t;
    }
    v0 += mesh->mNumVertices;
  }
  ValidateTriangles(out.vertices_B, out.triangles, "mesh", where);
  return out;
}

}  // namespace pliant::render

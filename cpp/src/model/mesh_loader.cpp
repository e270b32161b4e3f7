#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <cstdint>
#include <filesystem>
#include <functional>

#include "advplan/error.hpp"
#include "advplan/limits.hpp"
#include "advplan/model/geometry.hpp"

namespace advplan {

std::shared_ptr<const TriangleMesh> load_mesh(const std::string& path, const Eigen::Vector3d& scale) {
  if (!std::filesystem::is_regular_file(path)) throw FileNotFound("cannot open mesh file '" + path + "'");
  if (!scale.allFinite() || (scale.array() == 0.0).any()) {
    throw std::invalid_argument("mesh '" + path + "': scale must be finite and non-zero");
  }
  std::error_code size_error;
  const std::uintmax_t bytes = std::filesystem::file_size(path, size_error);
  if (size_error) throw Error("cannot tell the size of mesh file '" + path + "': " + size_error.message());
  if (bytes > limits::kMeshBytes) {  // refused before assimp allocates what it claims
    throw Error("mesh file '" + path + "' is " + std::to_string(bytes) + " bytes, more than the " +
                std::to_string(limits::kMeshBytes >> 20) + " MiB a mesh may take");
  }
  Assimp::Importer importer;
  // Only geometry matters: no normals, materials or animation. ValidateDataStructure has assimp
  // check the scene it built (indices within their arrays) before advplan walks it.
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                                     aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw Error("cannot read mesh file '" + path + "': " + importer.GetErrorString());
  }

  auto mesh = std::make_shared<TriangleMesh>();
  mesh->source = path;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  // Walk the node tree so that meshes placed by node transforms land where the file puts them.
  // Counted before they are copied, so the limits hold before the memory is spent; the node tree
  // is walked recursively, so its depth is bounded too.
  std::int64_t vertex_count = 0, triangle_count = 0;
  const auto fail = [&](const std::string& what) { throw Error("mesh file '" + path + "': " + what); };
  std::function<void(const aiNode*, const aiMatrix4x4&, int)> visit = [&](const aiNode* node, const aiMatrix4x4& parent,
                                                                          int depth) {
    if (depth > limits::kMeshNodeDepth) fail("its node tree is deeper than " + std::to_string(limits::kMeshNodeDepth) + " levels");
    const aiMatrix4x4 transform = parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      if (node->mMeshes[m] >= scene->mNumMeshes) fail("a node names mesh " + std::to_string(node->mMeshes[m]) + " of " +
                                                      std::to_string(scene->mNumMeshes));
      const aiMesh* part = scene->mMeshes[node->mMeshes[m]];
      vertex_count += part->mNumVertices;
      triangle_count += part->mNumFaces;
      if (vertex_count > limits::kMeshVertices || triangle_count > limits::kMeshTriangles) {
        fail("more than " + std::to_string(limits::kMeshVertices) + " vertices or " + std::to_string(limits::kMeshTriangles) +
             " faces (as the nodes place them)");
      }
      const int offset = static_cast<int>(vertices.size());
      for (unsigned v = 0; v < part->mNumVertices; ++v) {
        const aiVector3D p = transform * part->mVertices[v];
        vertices.emplace_back(p.x * scale.x(), p.y * scale.y(), p.z * scale.z());
      }
      for (unsigned f = 0; f < part->mNumFaces; ++f) {
        const aiFace& face = part->mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines carry no volume
        for (int k = 0; k < 3; ++k) {
          if (face.mIndices[k] >= part->mNumVertices) fail("a face names vertex " + std::to_string(face.mIndices[k]) + " of " +
                                                           std::to_string(part->mNumVertices));
        }
        triangles.emplace_back(offset + static_cast<int>(face.mIndices[0]), offset + static_cast<int>(face.mIndices[1]),
                               offset + static_cast<int>(face.mIndices[2]));
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) visit(node->mChildren[c], transform, depth + 1);
  };
  visit(scene->mRootNode, aiMatrix4x4(), 1);
  if (triangles.empty()) throw Error("mesh file '" + path + "' holds no triangles");

  mesh->vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (std::size_t i = 0; i < vertices.size(); ++i) mesh->vertices.row(static_cast<Eigen::Index>(i)) = vertices[i];
  mesh->triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (std::size_t i = 0; i < triangles.size(); ++i) mesh->triangles.row(static_cast<Eigen::Index>(i)) = triangles[i];
  if (!mesh->vertices.allFinite()) throw Error("mesh file '" + path + "' has NaN or infinite vertices");
  return mesh;
}

}  // namespace advplan

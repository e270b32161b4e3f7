#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <filesystem>
#include <functional>

#include "advplan/error.hpp"
#include "advplan/model/geometry.hpp"

namespace advplan {

std::shared_ptr<const TriangleMesh> load_mesh(const std::string& path, const Eigen::Vector3d& scale) {
  if (!std::filesystem::is_regular_file(path)) throw FileNotFound("cannot open mesh file '" + path + "'");
  if (!scale.allFinite() || (scale.array() == 0.0).any()) {
    throw std::invalid_argument("mesh '" + path + "': scale must be finite and non-zero");
  }
  Assimp::Importer importer;
  // Only geometry matters: no normals, materials or animation.
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw Error("cannot read mesh file '" + path + "': " + importer.GetErrorString());
  }

  auto mesh = std::make_shared<TriangleMesh>();
  mesh->source = path;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  // Walk the node tree so that meshes placed by node transforms land where the file puts them.
  std::function<void(const aiNode*, const aiMatrix4x4&)> visit = [&](const aiNode* node, const aiMatrix4x4& parent) {
    const aiMatrix4x4 transform = parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      const aiMesh* part = scene->mMeshes[node->mMeshes[m]];
      const int offset = static_cast<int>(vertices.size());
      for (unsigned v = 0; v < part->mNumVertices; ++v) {
        const aiVector3D p = transform * part->mVertices[v];
        vertices.emplace_back(p.x * scale.x(), p.y * scale.y(), p.z * scale.z());
      }
      for (unsigned f = 0; f < part->mNumFaces; ++f) {
        const aiFace& face = part->mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines carry no volume
        triangles.emplace_back(offset + static_cast<int>(face.mIndices[0]), offset + static_cast<int>(face.mIndices[1]),
                               offset + static_cast<int>(face.mIndices[2]));
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) visit(node->mChildren[c], transform);
  };
  visit(scene->mRootNode, aiMatrix4x4());
  if (triangles.empty()) throw Error("mesh file '" + path + "' holds no triangles");

  mesh->vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (std::size_t i = 0; i < vertices.size(); ++i) mesh->vertices.row(static_cast<Eigen::Index>(i)) = vertices[i];
  mesh->triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (std::size_t i = 0; i < triangles.size(); ++i) mesh->triangles.row(static_cast<Eigen::Index>(i)) = triangles[i];
  if (!mesh->vertices.allFinite()) throw Error("mesh file '" + path + "' has NaN or infinite vertices");
  return mesh;
}

}  // namespace advplan

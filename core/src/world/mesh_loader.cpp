#include "world/mesh_loader.hpp"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <filesystem>
#include <functional>

#include "vantage/error.hpp"

namespace vantage::core {

sdk::MeshShape loadMesh(const std::string& path, double scale) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, 0, "mesh file not found");
  if (!fs::is_regular_file(path, ec)) throw InputError(path, 0, "mesh path is not a regular file");
  if (!(scale > 0.0) || !std::isfinite(scale)) throw InputError(path, 0, "mesh scale must be a positive number");

  Assimp::Importer importer;
  // Geometry is taken in the file's own axes, as URDF and scenario poses expect: assimp would
  // otherwise turn a Z-up COLLADA file into its Y-up convention.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || scene->mRootNode == nullptr) {
    throw InputError(path, 0, std::string("cannot read mesh: ") + importer.GetErrorString());
  }

  sdk::MeshShape mesh;
  mesh.path = path;
  mesh.scale = scale;
  // Walk the node tree so that each mesh gets its node's transform (COLLADA and glTF
  // place parts with node transforms).
  std::function<void(const aiNode*, const aiMatrix4x4&)> walk = [&](const aiNode* node,
                                                                   const aiMatrix4x4& parent) {
    const aiMatrix4x4 transform = parent * node->mTransformation;
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      const aiMesh* m = scene->mMeshes[node->mMeshes[i]];
      if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
      const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
      for (unsigned v = 0; v < m->mNumVertices; ++v) {
        const aiVector3D p = transform * m->mVertices[v];
        mesh.vertices.emplace_back(scale * p.x, scale * p.y, scale * p.z);
      }
      for (unsigned f = 0; f < m->mNumFaces; ++f) {
        const aiFace& face = m->mFaces[f];
        if (face.mNumIndices != 3) continue;
        mesh.triangles.push_back({base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) walk(node->mChildren[c], transform);
  };
  walk(scene->mRootNode, aiMatrix4x4{});

  if (mesh.triangles.empty()) throw InputError(path, 0, "mesh has no triangles");
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) throw InputError(path, 0, "mesh has a vertex that is not a finite number");
  return mesh;
}

}  // namespace vantage::core

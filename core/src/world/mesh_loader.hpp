#pragma once
// Loads triangle meshes through assimp (OBJ, STL, COLLADA, glTF and every other format it reads).

#include <string>

#include "vantage/sdk/types.hpp"

namespace vantage::core {

// Reads @p path, scales it, and returns its triangles in the file's frame. Throws
// InputError naming the file when it is missing, unreadable, corrupt or has no triangles.
sdk::MeshShape loadMesh(const std::string& path, double scale);

}  // namespace vantage::core

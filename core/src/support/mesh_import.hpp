#pragma once
// Mesh import as the engine does it (its importer process, its cache), for the bench's
// comparison of import paths.

#include <string>

#include "vantage/mesh_import.hpp"

namespace vantage::support {

/// Imports @p path through the engine's importer process (cached by content); throws
/// InputError naming the file.
void importMesh(const std::string& path, double scale, const MeshLimits& limits);

}  // namespace vantage::support

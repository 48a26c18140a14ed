#include "support/mesh_import.hpp"

#include "world/mesh_loader.hpp"

namespace vantage::support {

void importMesh(const std::string& path, double scale, const MeshLimits& limits) { (void)core::loadMesh(path, scale, limits); }

}  // namespace vantage::support

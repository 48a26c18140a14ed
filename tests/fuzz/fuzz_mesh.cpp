// Mesh import as the host runs it: assimp in a child process, its answer read back over the
// pipe and checked (sizes, indices) by the host. A crash in assimp ends the child only; what
// this target checks is that the host side never crashes, whatever the child sends.
//
// With VANTAGE_FUZZ_MESH_IN_PROCESS=1 (campaigns) the same import and limits run in this
// process, as `meshes.import_in: host` does: a fork per input makes the default mode run at
// about 12 inputs a second, and this one shows whether assimp's reader itself survives them.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "world/mesh_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // OBJ: a text format, so that mutations reach the reader rather than a magic-number check.
  const std::string path = vantage::fuzz::inputFile("mesh.obj", data, size);
  static const bool in_process = std::getenv("VANTAGE_FUZZ_MESH_IN_PROCESS") != nullptr;
  vantage::MeshLimits limits;
  limits.cpu_seconds = 2;
  limits.memory_bytes = 512ull << 20;
  limits.isolated = !in_process;
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::core::loadMesh(path, 1.0, limits);
  });
}

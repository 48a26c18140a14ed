// Mesh import as the host runs it: assimp in a child process, its answer read back over the
// pipe and checked (sizes, indices) by the host. A crash in assimp ends the child only; what
// this target checks is that the host side never crashes, whatever the child sends.
#include "fuzz_support.hpp"
#include "world/mesh_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // OBJ: a text format, so that mutations reach the reader rather than a magic-number check.
  const std::string path = vantage::fuzz::inputFile("mesh.obj", data, size);
  vantage::MeshLimits limits;
  limits.cpu_seconds = 2;
  limits.memory_bytes = 512ull << 20;
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::core::loadMesh(path, 1.0, limits);
  });
}

// Mesh import as the host runs it: assimp in the importer process, its answer read back
// over the socket and checked (sizes, indices) by the host. A crash in assimp ends the
// importer process only; what this target checks is that the host side never crashes,
// whatever the importer does or sends, in every format the default allow-list reads.
//
// The first byte picks the format (its extension: the reader is chosen by it, never by
// content); the rest is the file. Seeds: tests/fuzz/corpus/mesh/<format>-<name>.
#include <array>

#include "fuzz_support.hpp"
#include "world/mesh_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::array<const char*, 5> kFormats{"stl", "obj", "dae", "gltf", "glb"};
  if (size == 0) return 0;
  const std::string name = std::string("mesh.") + kFormats[data[0] % kFormats.size()];
  const std::string path = vantage::fuzz::inputFile(name, data + 1, size - 1);
  vantage::MeshLimits limits;
  // A quarter of a second: assimp's COLLADA reader takes minutes on some mutated files, and
  // those would otherwise be most of a campaign's time.
  limits.cpu_seconds = 0.25;
  limits.memory_bytes = 512ull << 20;
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::core::loadMesh(path, 1.0, limits);
  });
}

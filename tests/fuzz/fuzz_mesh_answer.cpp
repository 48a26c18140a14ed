// The host's reading of the importer process's answers. The process is the host's own code,
// but it runs assimp, and a memory error there may leave it sending anything: whatever the
// bytes, the host reads a mesh or an InputError, and never trusts a size it has not checked.
#include "fuzz_support.hpp"
#include "world/mesh_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string answer(reinterpret_cast<const char*>(data), size);
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::core::decodeImporterAnswer("mesh.obj", vantage::MeshLimits{}, answer);
  });
}

// The deployment parser (relations, rules, ontology, mirror, beliefs, meshes, history).
#include "fuzz_support.hpp"
#include "vantage/deployment.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vantage::fuzz::inputFile("deployment.yaml", data, size);
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::loadDeployment(path);
  });
}

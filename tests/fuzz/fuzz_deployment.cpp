// The deployment parser (relations, rules, ontology, mirror, beliefs, meshes, history).
#include "fuzz_support.hpp"
#include "vantage/deployment.hpp"
#include "vantage/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vantage::fuzz::inputFile("deployment.yaml", data, size);
  try {
    (void)vantage::loadDeployment(path);
  } catch (const vantage::InputError&) {
  } catch (const vantage::UsageError&) {
  }
  return 0;
}

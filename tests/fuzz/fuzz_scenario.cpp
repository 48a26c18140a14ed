// The scenario parser (YAML, every field, URDFs and meshes it names) on arbitrary bytes.
#include "fuzz_support.hpp"
#include "vantage/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vantage::fuzz::inputFile("scenario.yaml", data, size);
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::loadScenario(path);
  });
}

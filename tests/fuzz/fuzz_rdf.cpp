// RDF import (N-Quads through serd, then the ontology's mapping to facts).
#include "fuzz_support.hpp"
#include "vantage/rdf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vantage::fuzz::inputFile("facts.nq", data, size);
  return vantage::fuzz::expectOnlyInputErrors([&] {
    (void)vantage::importFacts(path, vantage::Ontology{}, "");
  });
}

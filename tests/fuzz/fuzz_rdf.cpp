// RDF import (N-Quads through serd, then the ontology's mapping to facts).
#include "fuzz_support.hpp"
#include "vantage/error.hpp"
#include "vantage/rdf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vantage::fuzz::inputFile("facts.nq", data, size);
  try {
    (void)vantage::importFacts(path, vantage::Ontology{}, "");
  } catch (const vantage::InputError&) {
  } catch (const vantage::UsageError&) {
  }
  return 0;
}

// A SPARQL mirror fed by an engine: the knowledge-level mirror (knowledge/sparql_mirror.cpp)
// knows facts and updates only; this joins it to the engine's current models and updates.
#include "vantage/engine.hpp"
#include "vantage/rdf.hpp"

namespace vantage {

void SparqlMirror::attach(Engine& engine) {
  std::vector<FactChange> current;
  for (const auto& m : engine.models())
    for (auto& f : engine.facts(m)) current.push_back({FactChange::Op::Add, std::move(f), 0.0});
  begin(current);
  engine.subscribeUpdates(updateSink());
}

}  // namespace vantage

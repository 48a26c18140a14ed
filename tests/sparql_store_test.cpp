// The mirror against a real SPARQL 1.1 store (Virtuoso, started by .ci/virtuoso): after every
// step of a scenario, the store's graphs hold exactly the engine's models, removals included.
// The endpoint comes from VANTAGE_SPARQL_ENDPOINT; with VANTAGE_REQUIRE_SPARQL=1 (as .ci/test
// sets it) a missing endpoint is a failure, not a skip.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <set>

#include "test_support.hpp"
#include "vantage/rdf.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;

namespace {

std::string endpoint() {
  const char* e = std::getenv("VANTAGE_SPARQL_ENDPOINT");
  return e ? e : "";
}

bool required() {
  const char* r = std::getenv("VANTAGE_REQUIRE_SPARQL");
  return r && std::string(r) == "1";
}

std::string term(const nlohmann::json& t) {
  const std::string type = t.at("type");
  std::string value = t.at("value");
  if (type == "uri") return "<" + value + ">";
  // Literals compare by value: a store may keep xsd:boolean true as its other lexical form, 1.
  if (t.value("datatype", "") == "http://www.w3.org/2001/XMLSchema#boolean") {
    if (value == "1") value = "true";
    if (value == "0") value = "false";
  }
  std::string out = "\"" + value + "\"";
  if (t.contains("datatype")) out += "^^<" + t.at("datatype").get<std::string>() + ">";
  return out;
}

std::set<std::string> storeContent(const SparqlMirror& mirror, const std::string& graphs) {
  const auto results = nlohmann::json::parse(mirror.select(
      "SELECT ?g ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } FILTER(STRSTARTS(STR(?g), \"" + graphs + "\")) }"));
  std::set<std::string> out;
  for (const auto& b : results.at("results").at("bindings"))
    out.insert(term(b.at("g")) + " " + term(b.at("s")) + " " + term(b.at("p")) + " " + term(b.at("o")));
  return out;
}

std::set<std::string> engineContent(const Engine& engine, const Ontology& o) {
  std::set<std::string> out;
  for (const auto& m : engine.models())
    for (const auto& f : engine.facts(m)) {
      const Quad q = toQuad(f, o);
      out.insert(q.graph + " " + q.subject + " " + q.predicate + " " + q.object);
    }
  return out;
}

}  // namespace

TEST_CASE("sparql: Virtuoso holds exactly the engine's models after every step", "[sparql][virtuoso]") {
  if (endpoint().empty()) {
    if (required()) FAIL("VANTAGE_SPARQL_ENDPOINT is not set, and VANTAGE_REQUIRE_SPARQL=1");
    WARN("VANTAGE_SPARQL_ENDPOINT is not set: start a store with `.ci/virtuoso start DIR` to run this test");
    return;
  }
  Ontology o;
  o.graphs = "http://vantage.test/" + std::to_string(::getpid()) + "/models/";  // this run's graphs only
  MirrorOptions options;
  options.endpoint = endpoint();
  ScenarioReplay replay(loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/paper_fig5.yaml"), testing::realPlugins());
  SparqlMirror mirror(options, o);
  mirror.attach(replay.engine());
  std::size_t removals = 0;
  for (std::size_t i = 0; i < replay.size(); ++i) {
    const auto outcome = replay.run(i);
    for (const auto& c : outcome.changes) removals += c.op == FactChange::Op::Remove;
    REQUIRE(mirror.flush(std::chrono::seconds(20)));
    INFO("after step " << outcome.step->label << "; last error: " << mirror.lastError());
    const auto store = storeContent(mirror, o.graphs), engine = engineContent(replay.engine(), o);
    std::vector<std::string> extra, missing;
    std::set_difference(store.begin(), store.end(), engine.begin(), engine.end(), std::back_inserter(extra));
    std::set_difference(engine.begin(), engine.end(), store.begin(), store.end(), std::back_inserter(missing));
    CHECK(extra == std::vector<std::string>{});
    CHECK(missing == std::vector<std::string>{});
    CHECK(store.size() > 20);
  }
  CHECK(removals > 30);  // the scenario takes facts away, and the store lost them too

  // A second mirror attached later (a restarted host) clears and resends: the same content.
  const auto before = storeContent(mirror, o.graphs);
  {
    SparqlMirror again(options, o);
    again.attach(replay.engine());
    REQUIRE(again.flush(std::chrono::seconds(20)));
    CHECK(storeContent(again, o.graphs) == before);
  }
  // Attached to an engine that knows nothing, a clearing mirror leaves none of these graphs.
  Engine empty(Deployment{}, testing::realPlugins());
  SparqlMirror cleaner(options, o);
  cleaner.attach(empty);
  REQUIRE(cleaner.flush(std::chrono::seconds(20)));
  CHECK(storeContent(cleaner, o.graphs).empty());
}

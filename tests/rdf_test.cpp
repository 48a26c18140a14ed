// The models as RDF: the ontology mapping, N-Quads and Turtle both ways, SPARQL Update text,
// prior knowledge in scenarios, and a mirror whose store is down.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <set>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/journal.hpp"
#include "vantage/rdf.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
namespace fs = std::filesystem;
using Op = FactChange::Op;

namespace {
using testing::fact;

std::string data(const std::string& name) { return std::string(VANTAGE_TEST_DATA_DIR) + "/rdf/" + name; }

std::set<std::string> triples(const std::vector<FactRecord>& facts) {
  std::set<std::string> out;
  for (const auto& f : facts) out.insert(f.model + " " + f.subject + " " + f.predicate + " " + f.object);
  return out;
}

std::string tempFile(const std::string& name) {
  return (fs::temp_directory_path() / ("vantage-rdf-" + std::to_string(::getpid()) + "-" + name)).string();
}
}  // namespace

TEST_CASE("rdf: entities are IRIs, values are literals, each model a graph", "[rdf]") {
  const Ontology oro;
  const Quad on = toQuad(fact("CUP", "isOn", "TABLE", "ACHILE"), oro);
  CHECK(on.graph == "<http://kb.openrobots.org/models/ACHILE>");
  CHECK(on.subject == "<http://kb.openrobots.org#CUP>");
  CHECK(on.predicate == "<http://kb.openrobots.org#isOn>");
  CHECK(on.object == "<http://kb.openrobots.org#TABLE>");
  CHECK(toQuad(fact("CUP", "isVisible", "true", "JIDO"), oro).object ==
        "\"true\"^^<http://www.w3.org/2001/XMLSchema#boolean>");
  CHECK(toQuad(fact("CUP", "isReachable", "false+", "JIDO"), oro).object == "\"false+\"");
  CHECK(toQuad(fact("CUP", "isLocatedAt", "front", "JIDO"), oro).object == "\"front\"");
}

TEST_CASE("rdf: the ontology is configurable, predicate by predicate", "[rdf][config]") {
  Ontology o;
  o.entities = "http://example.org/scene/";
  o.predicates["isLocatedAt"] = "http://example.org/spatial#locatedIn";
  CHECK(toQuad(fact("CUP", "isLocatedAt", "front", "JIDO"), o).predicate == "<http://example.org/spatial#locatedIn>");
  CHECK(toQuad(fact("CUP", "isOn", "TABLE", "JIDO"), o).object == "<http://example.org/scene/TABLE>");
  CHECK(o.predicateName("http://example.org/spatial#locatedIn") == "isLocatedAt");
  CHECK(o.predicateName("http://kb.openrobots.org#isOn") == "isOn");
  CHECK_THROWS_WITH(o.predicateName("http://xmlns.com/foaf/0.1/name"), Catch::Contains("neither mapped"));
}

TEST_CASE("rdf: the deployment's ontology is read and checked", "[rdf][config]") {
  const std::string path = tempFile("deploy.yaml");
  std::ofstream(path) << "format: vantage-deployment/1\n"
                         "ontology:\n"
                         "  entities: http://example.org/scene/\n"
                         "  predicates: {isLocatedAt: 'http://example.org/spatial#locatedIn'}\n"
                         "  literal_objects: [isVisible]\n"
                         "mirror: {sparql: 'http://127.0.0.1:8890/sparql', clear: false}\n";
  const Deployment d = loadDeployment(path);
  REQUIRE(d.ontology);
  CHECK(d.ontology->entities == "http://example.org/scene/");
  CHECK(d.ontology->predicateIri("isLocatedAt") == "http://example.org/spatial#locatedIn");
  CHECK(d.ontology->literal_objects == std::set<std::string>{"isVisible"});
  REQUIRE(d.mirror);
  CHECK_FALSE(d.mirror->clear);
  std::ofstream(path) << "format: vantage-deployment/1\nontology:\n  entities: not an iri\n";
  CHECK_THROWS_WITH(loadDeployment(path), Catch::Contains(path + ":3") && Catch::Contains("ontology.entities") &&
                                              Catch::Contains("not an absolute IRI"));
  std::ofstream(path) << "format: vantage-deployment/1\nmirror: {sparql: 'ftp://x/'}\n";
  CHECK_THROWS_WITH(loadDeployment(path), Catch::Contains("mirror.sparql") && Catch::Contains("not an http:// URL"));
  fs::remove(path);
}

TEST_CASE("rdf: N-Quads export and import give back every model", "[rdf][export]") {
  ScenarioReplay replay(loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/paper_fig5.yaml"), testing::realPlugins());
  replay.runAll();
  std::vector<FactRecord> all;
  for (const auto& m : replay.engine().models())
    for (auto& f : replay.engine().facts(m)) all.push_back(std::move(f));
  REQUIRE(all.size() > 50);
  const std::string path = tempFile("models.nq");
  exportFacts(all, Ontology{}, path);
  const auto back = importFacts(path, Ontology{});
  CHECK(back.size() == all.size());
  CHECK(triples(back) == triples(all));
  for (const auto& f : back) CHECK(f.source == "import");
  fs::remove(path);
}

TEST_CASE("rdf: Turtle holds one model and imports into the one named", "[rdf][export]") {
  std::vector<FactRecord> facts{fact("CUP", "isOn", "TABLE", "ACHILE"), fact("CUP", "isVisible", "false", "ACHILE"),
                                fact("CUP", "isLocatedAt", "left", "ACHILE")};
  const std::string path = tempFile("achile.ttl");
  exportFacts(facts, Ontology{}, path);
  CHECK(triples(importFacts(path, Ontology{}, "ACHILE")) == triples(facts));
  CHECK_THROWS_WITH(importFacts(path, Ontology{}), Catch::Contains("no model was given"));
  facts.push_back(fact("CUP", "isOn", "TABLE", "JIDO"));
  CHECK_THROWS_WITH(exportFacts(facts, Ontology{}, path), Catch::Contains("Turtle holds one model"));
  fs::remove(path);
  // Prefixed names are expanded against the document's prefixes.
  const auto achile = importFacts(data("achile.ttl"), Ontology{}, "ACHILE");
  CHECK(triples(achile) == std::set<std::string>{"ACHILE ACHILE likes BOOK", "ACHILE ACHILE likes CUP",
                                                 "ACHILE BOOK belongsTo ACHILE"});
}

TEST_CASE("rdf: a boolean in its other lexical form reads as true or false", "[rdf][import]") {
  const std::string path = tempFile("bool.nq");
  std::ofstream(path) << "<http://kb.openrobots.org#CUP> <http://kb.openrobots.org#isVisible> "
                         "\"1\"^^<http://www.w3.org/2001/XMLSchema#boolean> <http://kb.openrobots.org/models/JIDO> .\n"
                         "<http://kb.openrobots.org#BOX> <http://kb.openrobots.org#isVisible> "
                         "\"0\"^^<http://www.w3.org/2001/XMLSchema#boolean> <http://kb.openrobots.org/models/JIDO> .\n";
  CHECK(triples(importFacts(path, Ontology{})) ==
        std::set<std::string>{"JIDO CUP isVisible true", "JIDO BOX isVisible false"});
  fs::remove(path);
}

TEST_CASE("rdf: bad RDF is refused, naming the file and what is wrong", "[rdf][errors]") {
  CHECK_THROWS_WITH(importFacts(data("bad_syntax.nq"), Ontology{}),
                    Catch::Contains(data("bad_syntax.nq")) && Catch::Contains("line 2"));
  CHECK_THROWS_WITH(importFacts(data("foreign_predicate.nq"), Ontology{}),
                    Catch::Contains("statement 2") && Catch::Contains("<http://xmlns.com/foaf/0.1/name>"));
  CHECK_THROWS_WITH(importFacts(data("foreign_entity.nq"), Ontology{}),
                    Catch::Contains("the subject <http://example.org/CUP> is not in the entity namespace"));
  CHECK_THROWS_WITH(importFacts(data("no_graph.nq"), Ontology{}), Catch::Contains("no graph"));
  CHECK_THROWS_WITH(importFacts(data("missing.nq"), Ontology{}), Catch::Contains("cannot read"));
  CHECK_THROWS_WITH(importFacts(data("prior.rdf"), Ontology{}), Catch::Contains(".nq (N-Quads) or .ttl"));
}

TEST_CASE("rdf: a SPARQL update removes first, then adds, graph by graph", "[rdf][sparql]") {
  FactUpdate u;
  u.changes = {{Op::Remove, fact("CUP", "isOn", "BOOK", "JIDO"), 1.0},
               {Op::Remove, fact("CUP", "isOn", "BOOK", "ACHILE"), 1.0},
               {Op::Add, fact("CUP", "isVisible", "true", "JIDO"), 1.0}};
  const std::string text = sparqlUpdate(u, Ontology{});
  CHECK(text ==
        "DELETE DATA {\n"
        "  GRAPH <http://kb.openrobots.org/models/ACHILE> {\n"
        "    <http://kb.openrobots.org#CUP> <http://kb.openrobots.org#isOn> <http://kb.openrobots.org#BOOK> .\n"
        "  }\n"
        "  GRAPH <http://kb.openrobots.org/models/JIDO> {\n"
        "    <http://kb.openrobots.org#CUP> <http://kb.openrobots.org#isOn> <http://kb.openrobots.org#BOOK> .\n"
        "  }\n"
        "} ;\n"
        "INSERT DATA {\n"
        "  GRAPH <http://kb.openrobots.org/models/JIDO> {\n"
        "    <http://kb.openrobots.org#CUP> <http://kb.openrobots.org#isVisible> "
        "\"true\"^^<http://www.w3.org/2001/XMLSchema#boolean> .\n"
        "  }\n"
        "}");
  CHECK(sparqlUpdate(FactUpdate{}, Ontology{}).empty());
}

TEST_CASE("rdf: prior knowledge from a scenario's import joins the models and their rules", "[rdf][import]") {
  ScenarioReplay replay(loadScenario(data("prior_knowledge.yaml")), testing::realPlugins());
  const auto s = replay.run(0);
  CHECK(testing::changed(s.changes, Op::Add, "JIDO", "CUP", "belongsTo", "ACHILE"));
  CHECK(testing::changed(s.changes, Op::Add, "ACHILE", "BOOK", "belongsTo", "ACHILE"));  // from the Turtle file
  CHECK_FALSE(testing::changed(s.changes, Op::Add, "JIDO", "BOOK", "belongsTo", "ACHILE"));
  // The rule joins imported and computed facts, in each model apart.
  CHECK(testing::changed(s.changes, Op::Add, "JIDO", "ACHILE", "mayWant", "CUP"));
  CHECK(testing::changed(s.changes, Op::Add, "ACHILE", "ACHILE", "mayWant", "BOOK"));
  CHECK_FALSE(testing::changed(s.changes, Op::Add, "JIDO", "ACHILE", "mayWant", "BOOK"));
  for (const auto& f : replay.engine().facts("JIDO"))
    if (f.predicate == "belongsTo") CHECK(f.source == "import " + data("prior.nq"));
}

TEST_CASE("rdf: a scenario importing facts of an unknown model is refused", "[rdf][import][errors]") {
  const std::string nq = tempFile("ghost.nq"), yaml = tempFile("ghost.yaml");
  std::ofstream(nq) << "<http://kb.openrobots.org#CUP> <http://kb.openrobots.org#belongsTo> "
                       "<http://kb.openrobots.org#GHOST> <http://kb.openrobots.org/models/GHOST> .\n";
  std::ofstream(yaml) << "format: vantage-scenario/1\nimport:\n  - {file: " << fs::path(nq).filename().string()
                      << "}\nagents:\n  - {id: JIDO, kind: robot, pose: {xyz: [0, 0, 0]}}\n";
  CHECK_THROWS_WITH(ScenarioReplay(loadScenario(yaml), testing::realPlugins()),
                    Catch::Contains(nq) && Catch::Contains("model 'GHOST', which is no agent"));
  std::ofstream(yaml) << "format: vantage-scenario/1\nimport:\n  - {file: x.ttl}\n";
  CHECK_THROWS_WITH(loadScenario(yaml), Catch::Contains("import[0]") && Catch::Contains("not found"));
  fs::remove(nq);
  fs::remove(yaml);
}

TEST_CASE("rdf: a mirror whose store is down keeps its updates and says why", "[rdf][sparql][mirror]") {
  // The discard port: nothing answers HTTP there.
  MirrorOptions o;
  o.endpoint = "http://127.0.0.1:9/sparql";
  o.timeout = std::chrono::milliseconds(300);
  SparqlMirror mirror(o, Ontology{});
  Engine engine(Deployment{}, testing::realPlugins());
  engine.addAgent(testing::robot("JIDO", {-1, 0, 0}));
  engine.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
  mirror.attach(engine);
  engine.step(0.0);
  CHECK_FALSE(mirror.flush(std::chrono::milliseconds(400)));
  CHECK(mirror.pending() >= 2);  // the clear and the update; nothing dropped
  CHECK(mirror.delivered() == 0);
  CHECK_THAT(mirror.lastError(), Catch::Contains("http://127.0.0.1:9/sparql"));
  CHECK_THROWS_WITH(SparqlMirror(MirrorOptions{"https://example.org/sparql", true, {}}, Ontology{}),
                    Catch::Contains("not an http://host[:port]/path URL"));
}

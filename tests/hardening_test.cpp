// Inputs that once took the host down: each is committed under tests/data/hardening/ and
// must give a clean error naming where it is.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/journal.hpp"
#include "vantage/rdf.hpp"
#include "vantage/host/replay.hpp"
#include "world/mesh_loader.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <filesystem>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>
#include <fstream>

using namespace vantage;

namespace {
const std::string kData = std::string(VANTAGE_TEST_DATA_DIR) + "/hardening/";
}

TEST_CASE("hardening: a 30,000-character config value is checked in one linear pass", "[hardening]") {
  // An ontology IRI: once matched by a recursive std::regex, which overflowed the stack.
  try {
    loadDeployment(kData + "long_iri.yaml");
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 4);
    CHECK_THAT(e.what(), Catch::Contains("ontology.entities") && Catch::Contains("is not an absolute IRI") &&
                             Catch::Contains("(30020 characters)"));
    CHECK(std::string(e.what()).size() < 1000);  // the value is cut, not echoed whole
  }
  // A SPARQL endpoint URL: the deployment takes it (it is http://), the mirror refuses its port.
  const Deployment d = loadDeployment(kData + "long_sparql_url.yaml");
  REQUIRE(d.mirror);
  CHECK(d.mirror->sparql.size() > 30000);
  MirrorOptions options;
  options.endpoint = d.mirror->sparql;
  CHECK_THROWS_AS(SparqlMirror(options, Ontology{}), UsageError);
  // What is well formed still passes.
  options.endpoint = "http://127.0.0.1:8890/sparql";
  CHECK_NOTHROW(SparqlMirror(options, Ontology{}));
  for (const char* bad : {"http://", "http://:80/x", "http://host:/x", "http://host:12x/", "ftp://host/"}) {
    options.endpoint = bad;
    INFO(bad);
    CHECK_THROWS_AS(SparqlMirror(options, Ontology{}), UsageError);
  }
}

TEST_CASE("hardening: positions beyond the scene's bounds are refused at their line", "[hardening]") {
  try {
    loadScenario(kData + "far_viewer.yaml");
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 4);
    CHECK_THAT(e.what(), Catch::Contains("agents[0].pose.xyz") && Catch::Contains("within +-10000 m"));
  }
  // Through the API: the same bound, the scene left as it was.
  Engine engine({}, testing::realPlugins());
  engine.addAgent(testing::human("A", {0, 0, 0}));
  CHECK_THROWS_AS(engine.move("A", sdk::testing::poseAt({1e18, 0, 0})), UsageError);
  CHECK_THROWS_AS(engine.setGaze("A", Vec3{0, 2e4, 0}), UsageError);
  CHECK_THROWS_AS(engine.addObject(testing::box("B", {0.1, std::nan(""), 0.1}, {1, 0, 0.8})), UsageError);
  CHECK_THROWS_AS(engine.addObject(testing::box("B", {0.1, -0.1, 0.1}, {1, 0, 0.8})), UsageError);
  CHECK(engine.sceneState().size() == 1);
  CHECK(engine.sceneState()[0].pose.translation().isZero());
}

TEST_CASE("hardening: URDF geometry and axes are checked, naming the file, link and joint", "[hardening]") {
  try {
    AgentSpec robot = testing::robot("R", {0, 0, 0});
    robot.urdf = kData + "zero_axis.urdf";
    Engine({}, testing::realPlugins()).addAgent(robot);
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Catch::Contains("zero_axis.urdf") && Catch::Contains("joint 'shoulder'") &&
                             Catch::Contains("is not a direction"));
  }
  try {
    AgentSpec robot = testing::robot("R", {0, 0, 0});
    robot.urdf = kData + "negative_box.urdf";
    Engine({}, testing::realPlugins()).addAgent(robot);
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Catch::Contains("negative_box.urdf") && Catch::Contains("link 'base' collision") &&
                             Catch::Contains("the box's y size must be a positive finite size"));
  }
}

TEST_CASE("hardening: a URDF that is not UTF-8 text is refused at its line before the XML reader sees it", "[hardening]") {
  // Found by fuzz_urdf: the XML reader skips a character by its lead byte, so a lead byte at
  // the end of the text made it read past the end (a heap overflow in TinyXML).
  try {
    AgentSpec robot = testing::robot("R", {0, 0, 0});
    robot.urdf = kData + "cut_utf8.urdf";
    Engine({}, testing::realPlugins()).addAgent(robot);
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 3);
    CHECK_THAT(e.what(), Catch::Contains("cut_utf8.urdf") && Catch::Contains("not UTF-8 text") &&
                             Catch::Contains("byte 0x98 at column 2") && Catch::Contains("cannot start a character"));
  }
  const auto dir = std::filesystem::temp_directory_path() / ("vantage_utf8_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string head = "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n  <link name=\"";
  const std::string tail = "\"/>\n</robot>\n";
  auto refusal = [&](const std::string& name) {
    std::ofstream((dir / "r.urdf").string(), std::ios::binary) << head << name << tail;
    AgentSpec robot = testing::robot("R", {0, 0, 0});
    robot.urdf = (dir / "r.urdf").string();
    try {
      Engine({}, testing::realPlugins()).addAgent(robot);
    } catch (const InputError& e) {
      CHECK(e.line() == 3);
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK_THAT(refusal("caf\xE9"), Catch::Contains("a character cut short") && Catch::Contains("0xE9 at column 18"));
  CHECK_THAT(refusal(std::string("a\0b", 3)), Catch::Contains("a NUL byte"));
  CHECK_THAT(refusal("\xC0\xAF"), Catch::Contains("an invalid character"));  // "/" written in two bytes
  CHECK_THAT(refusal("\xED\xA0\x80"), Catch::Contains("an invalid character"));  // a UTF-16 surrogate
  CHECK_THAT(refusal("\xBF"), Catch::Contains("cannot start a character"));
  // Characters beyond ASCII, well formed, are read (the link's name here).
  std::ofstream((dir / "ok.urdf").string(), std::ios::binary)
      << head << "bras_\xC3\xA9paule_\xE2\x9C\x8B" << "\"/>\n</robot>\n";
  AgentSpec robot = testing::robot("R", {0, 0, 0});
  robot.urdf = (dir / "ok.urdf").string();
  try {
    Engine({}, testing::realPlugins()).addAgent(robot);
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), !Catch::Contains("UTF-8"));  // refused for what it lacks, not its text
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("hardening: errors that once had no place name the file and line", "[hardening]") {
  try {
    loadScenario(kData + "deployment_directory.yaml");
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 3);
    CHECK_THAT(e.what(), Catch::Contains("is a directory, not a deployment file"));
  }
  CHECK_THROWS_WITH(loadDeployment(kData), Catch::Contains("is a directory, not a YAML file"));
  try {
    ScenarioReplay replay(loadScenario(kData + "query_agent_object.yaml"), testing::realPlugins());
    replay.runAll();
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 9);
    CHECK_THAT(e.what(), Catch::Contains("query: reachable takes object arguments, and 'B' is an agent"));
  }
}

namespace {
std::vector<FactRecord> chainFacts(int n) {
  std::vector<FactRecord> facts;
  for (int i = 0; i < n; ++i) {
    FactRecord f;
    f.model = "JIDO";
    f.subject = "O" + std::to_string(i);
    f.predicate = i % 2 ? "isOn" : "isNextTo";
    f.object = "O" + std::to_string(i + 1);
    facts.push_back(f);
  }
  return facts;
}
}  // namespace

TEST_CASE("hardening: a query is capped in answers and time, with a clear error", "[hardening][query]") {
  const auto facts = chainFacts(400);
  // Four unconstrained patterns: 400^4 answers. Capped, not evaluated to exhaustion.
  const Query everything = parseQuery("?a ?p ?b, ?c ?q ?d, ?e ?r ?f, ?g ?s ?h");
  CHECK_THROWS_WITH(matchQuery(everything, "JIDO", facts),
                    Catch::Contains("has more than 100000 answers in model 'JIDO'") && Catch::Contains("bind more"));
  QueryLimits quick;
  quick.max_answers = std::numeric_limits<std::size_t>::max();
  quick.seconds = 0.2;
  CHECK_THROWS_WITH(matchQuery(parseQuery("?a ?p ?b, ?c ?q ?d, ?e ?r ?f, ?g ?s O3"), "JIDO", facts, quick),
                    Catch::Contains("took more than its 0.2 s"));
  try {
    matchQuery(everything, "JIDO", facts);
  } catch (const UsageError& e) {
    CHECK(e.field() == "query");
  }
  // Through the engine: the same error, and the limits are the caller's.
  Engine engine({}, testing::realPlugins());
  engine.addAgent(testing::robot("JIDO", {-1, 0, 0}));
  engine.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
  for (int i = 0; i < 6; ++i) engine.addObject(testing::box("B" + std::to_string(i), {0.05, 0.05, 0.05}, {-0.3 + 0.12 * i, 0, 0.775}));
  engine.step(0);
  AskOptions few;
  few.limits.max_answers = 3;
  CHECK_THROWS_AS(engine.ask(parseQuery("?x isOn TABLE"), few), UsageError);
  CHECK(engine.ask(parseQuery("?x isOn TABLE"), AskOptions{}).size() >= 6);  // every model's
}

TEST_CASE("hardening: patterns are joined most-bound first, answers as written", "[hardening][query]") {
  const auto facts = chainFacts(4000);
  // Written scan-first: the last pattern is the one with a constant.
  const Query q = parseQuery("?a isOn ?b, ?b isNextTo ?c, ?c isOn O2000");
  const auto answers = matchQuery(q, "JIDO", facts);
  REQUIRE(answers.size() == 1);
  CHECK(answers[0].bindings.at("?a") == "O1997");
  // Each answer's facts follow the written patterns.
  REQUIRE(answers[0].facts.size() == 3);
  CHECK(answers[0].facts[0].subject == "O1997");
  CHECK(answers[0].facts[1].subject == "O1998");
  CHECK(answers[0].facts[2].object == "O2000");
  // A cross product the query asks for is still answered in full, within the cap.
  CHECK(matchQuery(parseQuery("?a isOn O2, ?b isOn O4"), "JIDO", chainFacts(10)).size() == 1);
  CHECK(matchQuery(parseQuery("?a isOn ?b, ?c isOn ?d"), "JIDO", chainFacts(10)).size() == 25);
}

TEST_CASE("hardening: history is kept for a bounded time and count, older answers are refused", "[hardening][history]") {
  Deployment d;
  d.history = HistorySetting{};
  d.history->keep_seconds = 5;
  d.history->keep_updates = 8;
  const auto journal = std::filesystem::temp_directory_path() / ("vantage_history_" + std::to_string(::getpid()) + ".db");
  std::filesystem::remove(journal);
  EngineOptions options = testing::realPlugins();
  options.journal_path = journal.string();
  {
    Engine engine(d, options);
    engine.addAgent(testing::robot("JIDO", {-1, 0, 0}));
    engine.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
    engine.addObject(testing::box("CUP", {0.05, 0.05, 0.05}, {0, 0, 0.775}));
    // The cup is lifted off the table and put back every second.
    for (int t = 0; t <= 40; ++t) {
      engine.move("CUP", sdk::testing::poseAt({0, 0, t % 2 ? 1.5 : 0.775}));
      engine.step(t);
    }
    REQUIRE(engine.historyKeptFrom());
    CHECK(*engine.historyKeptFrom() >= 35);
    for (const auto& period : engine.history("JIDO", {"CUP", "isOn", "TABLE"}))
      CHECK((!period.to || *period.to > 35));
    CHECK(engine.factsAt("JIDO", 38).size() > 0);
    CHECK_THROWS_WITH(engine.factsAt("JIDO", 2), Catch::Contains("before the history kept"));
    AskOptions past;
    past.at = 2;
    try {
      engine.ask(parseQuery("CUP isOn TABLE"), past);
      FAIL("a time before the history kept was answered");
    } catch (const UsageError& e) {
      CHECK(e.field() == "at");
      CHECK_THAT(e.message(), Catch::Contains("history.keep_seconds 5"));
    }
    past.at = 38;
    CHECK(engine.ask(parseQuery("CUP isOn TABLE"), past).size() == 1);
    // The journal's memory holds a window; the file every update (fewer than snapshot_every).
    const Journal* j = engine.journal();
    REQUIRE(j);
    CHECK(j->lastUpdate() == 41);
    CHECK(j->updates().size() <= 10);
    CHECK(j->firstInMemory() == 41 - j->updates().size() + 1);
    CHECK(j->lastChangeBeforeMemory() > 0);
  }
  Journal reopened(journal.string(), JournalSync::Full, JournalAccess::Inspect);
  CHECK(reopened.updates().size() == 41);
  std::filesystem::remove(journal);

  // As a deployment setting, each key checked at its line.
  const auto dir = std::filesystem::temp_directory_path() / "vantage_hardening_history";
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& text) {
    std::ofstream(dir / "deploy.yaml") << text;
    return (dir / "deploy.yaml").string();
  };
  const HistoryRetention r = loadDeployment(write("history:\n  keep_seconds: 60\n  keep_periods: 1000\n")).historyRetention();
  CHECK(r.keep_seconds == 60);
  CHECK(r.keep_periods == 1000);
  CHECK(r.keep_updates == HistoryRetention{}.keep_updates);
  CHECK_THROWS_WITH(loadDeployment(write("history:\n  keep_seconds: -1\n")),
                    Catch::Contains("deploy.yaml:2") && Catch::Contains("history.keep_seconds"));
  CHECK_THROWS_WITH(loadDeployment(write("history:\n  keep_periods: 2.5\n")),
                    Catch::Contains("deploy.yaml:2") && Catch::Contains("history.keep_periods"));
  CHECK_THROWS_WITH(loadDeployment(write("history:\n  keep: 3\n")), Catch::Contains("deploy.yaml:2"));
  // The journal's compaction: every N updates, or never.
  CHECK(loadDeployment(write("history:\n  snapshot_every: 0\n")).historyRetention().snapshot_every == 0);
  CHECK(loadDeployment(write("history:\n  snapshot_every: 250\n")).historyRetention().snapshot_every == 250);
  CHECK(r.snapshot_every == HistoryRetention{}.snapshot_every);
  CHECK_THROWS_WITH(loadDeployment(write("history:\n  snapshot_every: -3\n")),
                    Catch::Contains("deploy.yaml:2") && Catch::Contains("history.snapshot_every") &&
                        Catch::Contains("0 (never)"));
  CHECK_THROWS_WITH(loadDeployment(write("history:\n  snapshot_every: often\n")),
                    Catch::Contains("deploy.yaml:2") && Catch::Contains("history.snapshot_every"));
  std::filesystem::remove_all(dir);
}

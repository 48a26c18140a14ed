// Inputs that once took the host down: each is committed under tests/data/hardening/ and
// must give a clean error naming where it is.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/rdf.hpp"
#include "vantage/replay.hpp"

#include <cmath>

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

// Plugins through the real loading path: the built .so files, and deliberately broken ones.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/error.hpp"

using namespace vantage;
using namespace vantage::testing;

namespace {
const LoadProblem* problemFor(const LoadReport& report, const std::string& file_part) {
  for (const auto& p : report.problems)
    if (p.library.find(file_part) != std::string::npos) return &p;
  return nullptr;
}

}  // namespace

TEST_CASE("the relations load from their .so files and compute facts", "[loader]") {
  Engine engine({}, realPlugins());
  const auto& report = engine.loadReport();
  REQUIRE(report.problems.empty());
  REQUIRE(report.loaded.size() == 8);
  for (const auto& name : {"isOn", "isIn", "isNextTo", "isLocatedAt", "sees", "looksAt", "pointsAt", "reachable"}) {
    REQUIRE(engine.hasRelation(name));
    const auto it = std::find_if(report.loaded.begin(), report.loaded.end(),
                                 [&](const LoadedRelation& r) { return r.descriptor.name == name; });
    CHECK(it->library.find(".so") != std::string::npos);
  }
  tabletop(engine);
  engine.step(0.0);
  const auto jido = engine.facts("JIDO");
  CHECK(hasFact(jido, "BOOK", "isOn", "TABLE"));
  CHECK(hasFact(jido, "CUP", "isOn", "BOOK"));
  CHECK(hasFact(jido, "TOY", "isIn", "CRATE"));
  CHECK(hasFact(jido, "CRATE", "contains", "TOY"));
  CHECK(hasFact(jido, "BOOK", "isNextTo", "PEN"));
  CHECK(hasFact(jido, "PEN", "isNextTo", "BOOK"));
  CHECK(hasFact(jido, "CRATE", "isLocatedAt", "front"));
  CHECK(hasFact(jido, "CRATE", "isNear", "JIDO"));
  const auto achile = engine.facts("ACHILE");
  CHECK(hasFact(achile, "BOOK", "isOn", "TABLE"));
  CHECK(hasFact(achile, "CRATE", "isFar", "ACHILE"));
  CHECK_FALSE(hasFact(achile, "CRATE", "isNear", "JIDO"));  // Jido's location facts stay in Jido's model
  // Perspective: Jido's camera (1 m up, level) sees the book; the toy is hidden in the crate.
  CHECK(hasFact(jido, "BOOK", "isVisible", "true"));
  CHECK(hasFact(jido, "TOY", "isVisible", "false"));
  CHECK(hasFact(achile, "BOOK", "isVisible", "true"));
}

TEST_CASE("broken plugins each get their reason and the host goes on with the others", "[loader]") {
  EngineOptions options;
  options.plugin_paths = {VANTAGE_TEST_PLUGIN_DIR, VANTAGE_TEST_FIXTURE_DIR, "/nonexistent/vantage/plugins"};
  Engine engine({}, options);
  const auto& report = engine.loadReport();

  const LoadProblem* p = problemFor(report, "fixture_no_entry");
  REQUIRE(p);
  CHECK(p->failure == LoadFailure::NotAPlugin);
  CHECK_THAT(p->reason, Catch::Contains("vantage_abi_stamp"));

  p = problemFor(report, "libnot_a_library.so");
  REQUIRE(p);
  CHECK(p->failure == LoadFailure::NotAPlugin);

  p = problemFor(report, "fixture_wrong_abi");
  REQUIRE(p);
  CHECK(p->failure == LoadFailure::AbiMismatch);
  CHECK_THAT(p->reason, Catch::Contains("abi 101"));

  p = problemFor(report, "fixture_no_dependencies");
  REQUIRE(p);
  CHECK(p->failure == LoadFailure::InvalidDescription);
  CHECK(p->relation == "forgetful");
  CHECK_THAT(p->reason, Catch::Contains("no dependencies"));

  p = problemFor(report, "fixture_registration_throws");
  REQUIRE(p);
  CHECK(p->failure == LoadFailure::RegistrationThrew);
  CHECK_THAT(p->reason, Catch::Contains("calibration file"));

  p = problemFor(report, "fixture_duplicate_is_on");
  REQUIRE(p);
  CHECK(p->failure == LoadFailure::DuplicateName);
  CHECK_THAT(p->reason, Catch::Contains("libvantage_is_on.so"));

  p = problemFor(report, "/nonexistent/vantage/plugins");
  REQUIRE(p);
  CHECK(p->failure == LoadFailure::NotFound);

  // What runs at load (static constructors, registration) and ends the process, in a probe.
  for (const char* name : {"fixture_aborts_at_load", "fixture_exits_in_registration", "fixture_crashes_in_registration"}) {
    INFO(name);
    p = problemFor(report, name);
    REQUIRE(p);
    CHECK(p->failure == LoadFailure::CrashedWhileLoading);
    CHECK_THAT(p->reason, Catch::Contains("in its static constructors or registration; it was not loaded"));
  }
  CHECK_THAT(problemFor(report, "fixture_exits_in_registration")->reason, Catch::Contains("(exit 0)"));
#ifndef VANTAGE_SANITIZED_BUILD  // a sanitizer reports the signal itself, and exits
  CHECK_THAT(problemFor(report, "fixture_aborts_at_load")->reason, Catch::Contains("signal 6"));
  CHECK_THAT(problemFor(report, "fixture_crashes_in_registration")->reason, Catch::Contains("signal 11"));
#endif

  CHECK(report.problems.size() == 10);
  // The good ones run, from the real libraries (the duplicate lost: it came later).
  CHECK(engine.hasRelation("isOn"));
  CHECK(engine.hasRelation("fragile"));
  for (const auto& r : engine.relations())
    if (r.descriptor.name == "isOn") CHECK(r.library.find("libvantage_is_on.so") != std::string::npos);
}

TEST_CASE("a relation that throws while evaluating is isolated and reported", "[loader]") {
  EngineOptions options;
  options.plugin_paths = {VANTAGE_TEST_PLUGIN_DIR, VANTAGE_TEST_FIXTURE_DIR};
  Engine engine({}, options);
  tabletop(engine);
  engine.addObject(box("BOMB", {0.1, 0.1, 0.1}, {0.3, 0.3, 0.80}));
  engine.step(0.0);
  REQUIRE_FALSE(engine.failures().empty());
  for (const auto& f : engine.failures()) {
    CHECK(f.relation == "fragile");
    CHECK(f.subject == "BOMB");
    CHECK_THAT(f.message, Catch::Contains("cannot handle BOMB"));
  }
  const auto facts = engine.facts("JIDO");
  CHECK(hasFact(facts, "BOOK", "isTested", "yes"));   // the same relation, other pairs
  CHECK(hasFact(facts, "BOMB", "isOn", "TABLE"));     // the other relations, same object
  CHECK_FALSE(hasFact(facts, "BOMB", "isTested", "yes"));
  // The host keeps running.
  engine.move("BOOK", sdk::testing::poseAt({0.2, -0.2, 0.77}));
  CHECK_NOTHROW(engine.step(1.0));
}

TEST_CASE("the strict policy refuses to start when a plugin fails, naming each failure", "[loader]") {
  Deployment d;
  d.file = "deploy.yaml";
  d.policy = LoadPolicy::Strict;
  d.plugin_paths = {VANTAGE_TEST_FIXTURE_DIR};
  try {
    Engine engine(d);
    FAIL("a strict engine started with broken plugins");
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Catch::Contains("deploy.yaml"));
    CHECK_THAT(e.what(), Catch::Contains("registration threw"));
    CHECK_THAT(e.what(), Catch::Contains("ABI/version mismatch"));
  }
}

TEST_CASE("VANTAGE_PLUGIN_PATH is searched after the configured paths", "[loader]") {
  ::setenv("VANTAGE_PLUGIN_PATH", VANTAGE_TEST_FIXTURE_DIR, 1);
  EngineOptions options;
  options.plugin_paths = {VANTAGE_TEST_PLUGIN_DIR};
  Engine engine({}, options);
  ::unsetenv("VANTAGE_PLUGIN_PATH");
  const auto& searched = engine.loadReport().searched;
  REQUIRE(searched.size() >= 2);
  CHECK(searched[0] == VANTAGE_TEST_PLUGIN_DIR);
  CHECK(searched[1] == VANTAGE_TEST_FIXTURE_DIR);
  CHECK(engine.hasRelation("fragile"));
}

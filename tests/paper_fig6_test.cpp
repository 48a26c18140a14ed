// examples/paper_fig6.yaml: the reachability facts of figures 6.2 to 6.4 (section V.E), and
// the same facts when the deployment switches reachability to on_change.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
using vantage::testing::changed;
using vantage::testing::hasFact;
using Op = FactChange::Op;

namespace {
Scenario fig6() { return loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/paper_fig6.yaml"); }

std::vector<std::string> reachFacts(const std::vector<FactChange>& changes) {
  std::vector<std::string> out;
  for (const auto& c : changes)
    if (c.fact.predicate == "isReachable" && c.fact.subject == "SMALL_GREY_BOX")
      out.push_back(std::string(c.op == Op::Add ? "+" : "-") + c.fact.model + " " + c.fact.object);
  return out;
}
}  // namespace

TEST_CASE("paper figure 6: reachable by the robot, by the human, then not by the human", "[e2e][paper]") {
  const Scenario scenario = fig6();
  ScenarioReplay replay(scenario, testing::realPlugins());
  REQUIRE(replay.size() == 4);
  CHECK(reachFacts(replay.run(0).changes).empty());  // 6.1: on demand, nobody asked yet
  auto s = replay.run(1);                             // 6.2: "SMALL_GREY_BOX isReachable true to JIDO"
  CHECK(reachFacts(s.changes) == std::vector<std::string>{"+JIDO true"});
  s = replay.run(2);                                  // 6.3: "... true to ACHILE"
  CHECK(reachFacts(s.changes) == std::vector<std::string>{"+ACHILE true"});
  s = replay.run(3);                                  // 6.4: he moved away: "... false- to ACHILE"
  CHECK(reachFacts(s.changes) == (std::vector<std::string>{"-ACHILE true", "+ACHILE false-"}));
  const Engine& e = replay.engine();
  CHECK(hasFact(e.facts("JIDO"), "SMALL_GREY_BOX", "isReachable", "true"));
  CHECK(e.failures().empty());
}

TEST_CASE("on_change instead of on_demand changes when reachability facts appear, not what they are", "[e2e]") {
  Scenario eager = fig6();
  eager.deployment.relations["reachable"] =
      RelationSetting{"reachable", {}, std::nullopt, sdk::Trigger::OnChange, std::nullopt, {}, std::nullopt, std::nullopt};
  ScenarioReplay replay(eager, testing::realPlugins());
  // Every (object, agent) pair is evaluated at the first step, without a query.
  auto s = replay.run(0);
  CHECK(reachFacts(s.changes) == (std::vector<std::string>{"+ACHILE true", "+JIDO true"}));
  for (const char* o : {"BOTTLE", "TEDDY_BEAR", "SMALL_GREY_BOX"})
    for (const char* a : {"ACHILE", "JIDO"}) {
      bool stated = false;
      for (const auto& f : replay.engine().facts(a)) stated = stated || (f.subject == o && f.predicate == "isReachable");
      CHECK(stated);
    }
  CHECK(reachFacts(replay.run(1).changes).empty());  // the queries find nothing new
  CHECK(reachFacts(replay.run(2).changes).empty());
  // Achile's step away re-evaluates his pairs at once.
  s = replay.run(3);
  CHECK(reachFacts(s.changes) == (std::vector<std::string>{"-ACHILE true", "+ACHILE false-"}));
  CHECK(replay.engine().incrementalDiscrepancies().empty());
}

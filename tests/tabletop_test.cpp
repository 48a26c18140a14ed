// examples/tabletop.yaml end to end: the facts each step must add and remove.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
using vantage::testing::changed;
using vantage::testing::hasFact;
using Op = FactChange::Op;

TEST_CASE("tabletop: stack, contain, separate, move, take", "[e2e]") {
  const Scenario scenario = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/tabletop.yaml");
  ScenarioReplay replay(scenario, testing::realPlugins());
  REQUIRE(replay.size() == 6);
  Engine& e = replay.engine();

  auto s = replay.run(0);  // initial
  CHECK(s.step->label == "initial");
  for (const auto& model : {"ACHILE", "JIDO"}) {
    for (const auto& o : {"BOOK", "CUP", "CRATE", "BOWL"}) CHECK(changed(s.changes, Op::Add, model, o, "isOn", "TABLE"));
    CHECK(changed(s.changes, Op::Add, model, "BOWL", "isNextTo", "CRATE"));
    CHECK(changed(s.changes, Op::Add, model, "CRATE", "isNextTo", "BOWL"));
  }
  CHECK(changed(s.changes, Op::Add, "ACHILE", "BOOK", "isNear", "ACHILE"));
  CHECK(changed(s.changes, Op::Add, "JIDO", "BOOK", "isFar", "JIDO"));
  CHECK(changed(s.changes, Op::Add, "JIDO", "CRATE", "isNear", "JIDO"));
  CHECK(std::none_of(s.changes.begin(), s.changes.end(), [](const FactChange& c) { return c.op == Op::Remove; }));

  s = replay.run(1);  // stack: the cup onto the book
  for (const auto& model : {"ACHILE", "JIDO"}) {
    CHECK(changed(s.changes, Op::Remove, model, "CUP", "isOn", "TABLE"));
    CHECK(changed(s.changes, Op::Add, model, "CUP", "isOn", "BOOK"));
    CHECK(changed(s.changes, Op::Add, model, "CUP", "isAbove", "TABLE"));  // the deployment's rule
  }
  CHECK(s.changes.size() == 6);

  s = replay.run(2);  // contain: a toy in the crate
  // Jido perceives it (the scene is its perception); Achile cannot see into the closed crate,
  // so his model knows nothing of it.
  CHECK(changed(s.changes, Op::Add, "JIDO", "TOY", "isIn", "CRATE"));
  CHECK(changed(s.changes, Op::Add, "JIDO", "CRATE", "contains", "TOY"));
  CHECK_FALSE(changed(s.changes, Op::Add, "JIDO", "TOY", "isOn", "TABLE"));  // on the crate's floor
  CHECK_FALSE(changed(s.changes, Op::Add, "JIDO", "TOY", "isNextTo", "CRATE"));
  for (const auto& f : e.facts("ACHILE")) CHECK((f.subject != "TOY" || f.predicate == "isVisible"));
  CHECK(hasFact(e.facts("ACHILE"), "TOY", "isVisible", "false"));

  s = replay.run(3);  // separate: the cup beside the book
  for (const auto& model : {"ACHILE", "JIDO"}) {
    CHECK(changed(s.changes, Op::Remove, model, "CUP", "isOn", "BOOK"));
    CHECK(changed(s.changes, Op::Remove, model, "CUP", "isAbove", "TABLE"));
    CHECK(changed(s.changes, Op::Add, model, "CUP", "isOn", "TABLE"));
    CHECK(changed(s.changes, Op::Add, model, "BOOK", "isNextTo", "CUP"));
    CHECK(changed(s.changes, Op::Add, model, "CUP", "isNextTo", "BOOK"));
  }

  s = replay.run(4);  // move: the book to Jido's side, rotated
  CHECK(changed(s.changes, Op::Remove, "ACHILE", "BOOK", "isNear", "ACHILE"));
  CHECK(changed(s.changes, Op::Add, "ACHILE", "BOOK", "isFar", "ACHILE"));
  CHECK(changed(s.changes, Op::Remove, "JIDO", "BOOK", "isFar", "JIDO"));
  CHECK(changed(s.changes, Op::Add, "JIDO", "BOOK", "isNear", "JIDO"));
  CHECK(changed(s.changes, Op::Remove, "JIDO", "BOOK", "isNextTo", "CUP"));
  CHECK(changed(s.changes, Op::Add, "JIDO", "BOOK", "isNextTo", "BOWL"));
  CHECK(hasFact(e.facts("JIDO"), "BOOK", "isOn", "TABLE"));  // unchanged, so not printed
  CHECK_FALSE(changed(s.changes, Op::Add, "JIDO", "BOOK", "isOn", "TABLE"));

  s = replay.run(5);  // take: the toy is gone, and all it supported
  CHECK(changed(s.changes, Op::Remove, "JIDO", "TOY", "isIn", "CRATE"));
  CHECK(changed(s.changes, Op::Remove, "JIDO", "CRATE", "contains", "TOY"));
  for (const auto& model : {"ACHILE", "JIDO"})
    for (const auto& f : e.facts(model)) CHECK((f.subject != "TOY" && f.object != "TOY"));
  CHECK(e.incrementalDiscrepancies().empty());
  CHECK(e.failures().empty());
}

TEST_CASE("a posture change in a step keeps the agent and its on-demand facts", "[e2e]") {
  const Scenario scenario = loadScenario(std::string(VANTAGE_TEST_DATA_DIR) + "/posture_change.yaml");
  REQUIRE(scenario.steps[1].perception.agents.at(0).value.posture == sdk::Posture::Sitting);
  ScenarioReplay replay(scenario, testing::realPlugins());
  Engine& e = replay.engine();
  auto top = [&] {
    for (const auto& s : e.sceneState())
      if (s.id == "BOB") return s.box.max.z();
    return 0.0;
  };
  replay.run(0);
  const double standing = top();
  REQUIRE(hasFact(e.facts("BOB"), "MUG", "isReachable", "true"));
  const auto sat = replay.run(1);
  CHECK(top() < standing - 0.3);
  // The agent was not removed and added again: its reachability answer stays until asked again.
  CHECK(hasFact(e.facts("BOB"), "MUG", "isReachable", "true"));
  CHECK_FALSE(changed(sat.changes, Op::Remove, "BOB", "MUG", "isReachable", "true"));
}

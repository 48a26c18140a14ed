// examples/paper_fig5.yaml: every fact the paper lists for figures 5.1 to 5.4 (section V),
// in each agent's model, within the contract's vocabulary.
#include <catch2/catch.hpp>

#include "test_support.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
using vantage::testing::changed;
using vantage::testing::hasFact;
using Op = FactChange::Op;

namespace {
const char* const kAgents[] = {"ACHILE", "JIDO"};

// "O isLocated in FRONT of ACHILE and JIDO, O isVisible true to ACHILE and JIDO".
void checkInFrontAndVisible(const Engine& e, const std::string& o, const char* visible = "true") {
  for (const char* a : kAgents) {
    INFO(o << " for " << a);
    CHECK(hasFact(e.facts(a), o, "isLocatedAt", "front"));
    CHECK(hasFact(e.facts(a), o, "isVisible", visible));
  }
}

// "O isReachable V to A", with what blocks it for false+.
void checkReachable(const Engine& e, const char* agent, const std::string& o, const char* value,
                    const std::string& blocker = "") {
  INFO(o << " isReachable " << value << " to " << agent);
  bool found = false;
  for (const auto& f : e.facts(agent)) {
    if (f.subject != o || f.predicate != "isReachable") continue;
    found = true;
    CHECK(f.object == value);
    if (!blocker.empty())
      for (const auto& [k, v] : f.measurement)
        if (k == "blockers") CHECK_THAT(std::get<std::vector<std::string>>(v), Catch::VectorContains(blocker));
  }
  CHECK(found);
}

// Both models hold the fact (the paper's "for ACHILE and JIDO", and object-object facts).
void both(const Engine& e, const std::string& s, const std::string& p, const std::string& o) {
  for (const char* a : kAgents) {
    INFO(s << " " << p << " " << o << " in " << a << "'s model");
    CHECK(hasFact(e.facts(a), s, p, o));
  }
}
}  // namespace

TEST_CASE("paper figure 5: the facts of each step", "[e2e][paper]") {
  const Scenario scenario = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/paper_fig5.yaml");
  ScenarioReplay replay(scenario, testing::realPlugins());
  REQUIRE(replay.size() == 4);
  const Engine& e = replay.engine();

  SECTION("5.1 to 5.4") {
    // 5.1: the pink box on the table.
    auto s = replay.run(0);
    both(e, "PINK_BOX", "isOn", "TABLE");
    checkInFrontAndVisible(e, "PINK_BOX");
    for (const char* a : kAgents) checkReachable(e, a, "PINK_BOX", "true");
    CHECK(hasFact(e.facts("JIDO"), "JIDO", "looksAt", "PINK_BOX"));

    // 5.2: lifted, it reveals three objects; all relations of the pink box go.
    s = replay.run(1);
    both(e, "GREY_BOX", "isOn", "TABLE");
    both(e, "GREY_BOX", "isNextTo", "GREY_TAPE");
    both(e, "GREY_TAPE", "isOn", "TABLE");
    both(e, "GREY_TAPE", "isNextTo", "GREY_BOX");
    both(e, "ORANGE_BOX", "isOn", "GREY_BOX");
    CHECK_FALSE(hasFact(e.facts("JIDO"), "ORANGE_BOX", "isOn", "TABLE"));  // on the grey box, not the table
    for (const char* o : {"GREY_BOX", "GREY_TAPE", "ORANGE_BOX"}) {
      checkInFrontAndVisible(e, o);
      CHECK(hasFact(e.facts("JIDO"), "JIDO", "looksAt", o));
    }
    for (const char* o : {"GREY_BOX", "GREY_TAPE", "ORANGE_BOX"}) checkReachable(e, "ACHILE", o, "true");
    for (const char* o : {"GREY_TAPE", "ORANGE_BOX"}) checkReachable(e, "JIDO", o, "true");
    // The paper has the grey box reachable to Jido too; in this geometry the orange box sits
    // on it, and the Panda's wrist cannot get to its centre without going through it.
    checkReachable(e, "JIDO", "GREY_BOX", "false+", "ORANGE_BOX");
    for (const char* a : kAgents) {
      CHECK(changed(s.changes, Op::Remove, a, "PINK_BOX", "isOn", "TABLE"));
      CHECK(changed(s.changes, Op::Remove, a, "PINK_BOX", "isVisible", "true"));
      CHECK(changed(s.changes, Op::Remove, a, "PINK_BOX", "isLocatedAt", "front"));
      for (const auto& f : e.facts(a)) CHECK((f.subject != "PINK_BOX" && f.object != "PINK_BOX"));
    }
    CHECK(changed(s.changes, Op::Remove, "JIDO", "JIDO", "looksAt", "PINK_BOX"));

    // 5.3: the orange box beside the grey box and the tape; the pink box is seen again.
    s = replay.run(2);
    for (const char* a : kAgents) {
      CHECK(changed(s.changes, Op::Remove, a, "ORANGE_BOX", "isOn", "GREY_BOX"));
      CHECK(changed(s.changes, Op::Add, a, "ORANGE_BOX", "isOn", "TABLE"));
      CHECK(changed(s.changes, Op::Add, a, "ORANGE_BOX", "isNextTo", "GREY_BOX"));
      CHECK(changed(s.changes, Op::Add, a, "ORANGE_BOX", "isNextTo", "GREY_TAPE"));
    }
    both(e, "PINK_BOX", "isOn", "TABLE");  // the relations of 5.1, regenerated
    checkInFrontAndVisible(e, "PINK_BOX");
    CHECK(hasFact(e.facts("JIDO"), "JIDO", "looksAt", "PINK_BOX"));

    // 5.4: the pink box covers them: inside, not visible, their other relations kept.
    s = replay.run(3);
    for (const char* o : {"ORANGE_BOX", "GREY_BOX"}) {
      both(e, o, "isIn", "PINK_BOX");
      both(e, "PINK_BOX", "contains", o);
      for (const char* a : kAgents) {
        INFO(o << " for " << a);
        CHECK(changed(s.changes, Op::Remove, a, o, "isVisible", "true"));
        CHECK(changed(s.changes, Op::Add, a, o, "isVisible", "false"));
      }
    }
    // "isReachable false to JIDO and ACHILE": within reach, but only through the pink box.
    for (const char* a : kAgents)
      for (const char* o : {"ORANGE_BOX", "GREY_BOX"}) checkReachable(e, a, o, "false+", "PINK_BOX");
    CHECK(s.notices.empty());
    // "If you cannot see, you cannot tell": the hidden objects keep their relations.
    both(e, "GREY_BOX", "isOn", "TABLE");
    both(e, "ORANGE_BOX", "isNextTo", "GREY_BOX");
    both(e, "GREY_BOX", "isNextTo", "GREY_TAPE");
    CHECK(e.failures().empty());
    CHECK(e.incrementalDiscrepancies().empty());
  }
}

#include "reachable.hpp"

#include <catch2/catch.hpp>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::Reachable;
using vantage::sdk::testing::HarnessBase;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;
using vantage::sdk::testing::SceneSpec;

namespace {
struct Answer {
  std::string value;
  std::vector<std::string> blockers;
  bool solved = false;
  double distance = -1;
};

Answer ask(HarnessBase& h, const std::string& object, const std::string& agent) {
  h.query(object, agent);
  const auto facts = h.facts();
  Answer a;
  for (const auto& f : facts.all()) {
    if (f.subject != object || f.model != agent) continue;
    a.value = f.object;
    for (const auto& [k, v] : f.measurement) {
      if (k == "blockers") a.blockers = std::get<std::vector<std::string>>(v);
      if (k == "solved") a.solved = std::get<bool>(v);
      if (k == "distance") a.distance = std::get<double>(v);
    }
  }
  return a;
}

SceneSpec humanWith(double height, bool sitting, SceneBuilder b) {
  auto spec = b.human("ACHILE", height).at({0, 0, 0}).build();
  if (sitting) spec.entities.back().agent.posture = vantage::sdk::Posture::Sitting;
  return spec;
}
}  // namespace

TEST_CASE("on demand: nothing until asked", "[reachable]") {
  RelationHarness<Reachable> h{humanWith(1.75, false, SceneBuilder{}.sphere("BALL", 0.04).at({0.45, -0.2, 1.1}))};
  CHECK(h.facts().empty());
  CHECK(ask(h, "BALL", "ACHILE").value == "true");
  CHECK(h.contractViolations().empty());
}

TEST_CASE("within arm's length in free space: true - beyond: false-, for humans of several sizes", "[reachable]") {
  for (const double height : {1.55, 1.75, 1.95}) {
    for (const bool sitting : {false, true}) {
      INFO("height " << height << (sitting ? " sitting" : " standing"));
      const double shoulder = sitting ? 0.573 * height : 0.818 * height;
      RelationHarness<Reachable> h{humanWith(height, sitting,
                                             SceneBuilder{}
                                                 .sphere("NEAR", 0.03).at({0.28 * height, -0.1, shoulder - 0.1})
                                                 .sphere("FAR", 0.03).at({1.2 * height, 0, shoulder}))};
      CHECK(ask(h, "NEAR", "ACHILE").value == "true");
      const Answer far = ask(h, "FAR", "ACHILE");
      CHECK(far.value == "false-");
      CHECK_FALSE(far.solved);  // ruled out by the reach bound: no solver run
    }
  }
}

TEST_CASE("a target inside a closed box gives false+ with the box as the blocker", "[reachable]") {
  RelationHarness<Reachable> h{humanWith(1.75, false,
                                         SceneBuilder{}
                                             .box("CRATE", {0.3, 0.3, 0.3}).at({0.45, -0.15, 1.0})
                                             .sphere("BALL", 0.03).at({0.45, -0.15, 1.0}))};
  const Answer a = ask(h, "BALL", "ACHILE");
  CHECK(a.value == "false+");
  CHECK(a.blockers == std::vector<std::string>{"CRATE"});
  CHECK(a.distance <= 0.05);
}

TEST_CASE("a target behind a wall the arm must cross gives false+ naming the wall", "[reachable]") {
  RelationHarness<Reachable> h{humanWith(1.75, false,
                                         SceneBuilder{}
                                             .box("WALL", {0.02, 2.0, 2.0}).at({0.3, 0, 1.0}).furniture()
                                             .sphere("BALL", 0.03).at({0.45, -0.15, 1.2}))};
  const Answer a = ask(h, "BALL", "ACHILE");
  CHECK(a.value == "false+");
  CHECK(a.blockers == std::vector<std::string>{"WALL"});
  // The wall taken away, the same target is reachable.
  h.remove("WALL");
  CHECK(ask(h, "BALL", "ACHILE").value == "true");
}

TEST_CASE("the target itself is not an obstacle, the hand reaches into it", "[reachable]") {
  RelationHarness<Reachable> h{humanWith(1.75, false, SceneBuilder{}.box("BIG", {0.3, 0.3, 0.3}).at({0.55, -0.15, 1.0}))};
  CHECK(ask(h, "BIG", "ACHILE").value == "true");
}

TEST_CASE("the tolerance decides how close the hand must get", "[reachable]") {
  // Just past arm's length: out of reach with 5 cm, within it with 30 cm.
  const auto scene = humanWith(1.75, false, SceneBuilder{}.sphere("BALL", 0.03).at({1.12, -0.2, 1.2}));
  RelationHarness<Reachable> strict{scene};
  CHECK(ask(strict, "BALL", "ACHILE").value == "false-");
  RelationHarness<Reachable> loose{scene, {{"tolerance", 0.3}}};
  CHECK(ask(loose, "BALL", "ACHILE").value == "true");
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::Reachable)

#include "is_on.hpp"

#include <catch2/catch.hpp>
#include <random>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/matchers.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::IsOn;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::HasFact;
using vantage::sdk::testing::SceneBuilder;

namespace {
// A 1.2 x 0.8 table whose top is at z = 0.75.
SceneBuilder table() { return SceneBuilder{}.box("TABLE", {1.2, 0.8, 0.05}).at({0, 0, 0.725}).furniture(); }
}  // namespace

TEST_CASE("an object resting on the table is on it", "[isOn]") {
  RelationHarness<IsOn> h{table().box("CUP", {0.08, 0.08, 0.1}).at({0.1, 0, 0.80}).build()};
  CHECK(h.facts().contains({"CUP", "isOn", "TABLE", ""}));
  CHECK_FALSE(h.facts().contains({"TABLE", "isOn", "CUP"}));
  CHECK(h.facts().size() == 1);
  CHECK(h.contractViolations().empty());
}

TEST_CASE("moving the object off the table removes the fact", "[isOn]") {
  RelationHarness<IsOn> h{table().box("CUP", {0.08, 0.08, 0.1}).at({0.1, 0, 0.80}).build()};
  h.move("CUP", {2.0, 0, 0.05});
  const auto delta = h.step();
  CHECK(delta.removed({"CUP", "isOn", "TABLE"}));
  CHECK(delta.added_facts.empty());
  CHECK(h.facts().empty());
}

TEST_CASE("contact tolerance: a gap up to the tolerance counts - beyond it does not", "[isOn]") {
  // Cup bottom = z - 0.05; the table top is 0.75; default tolerance 0.03.
  auto at_gap = [](double gap) {
    RelationHarness<IsOn> h{table().box("CUP", {0.08, 0.08, 0.1}).at({0, 0, 0.80 + gap}).build()};
    return h.facts().contains({"CUP", "isOn", "TABLE"});
  };
  CHECK(at_gap(0.0));
  CHECK(at_gap(0.029));
  CHECK_FALSE(at_gap(0.031));
  CHECK(at_gap(-0.029));  // slightly sunk in, as perception noise gives
  CHECK_FALSE(at_gap(-0.031));
}

TEST_CASE("a lamp hanging above the table is not on it - unless the tolerance says so", "[isOn]") {
  auto scene = table().sphere("LAMP", 0.1).at({0, 0, 1.5}).build();
  RelationHarness<IsOn> strict{scene};
  CHECK(strict.facts().empty());
  RelationHarness<IsOn> loose{scene, {{"contact_tolerance", 1.0}}};
  CHECK(loose.facts().contains({"LAMP", "isOn", "TABLE"}));
}

TEST_CASE("the centre must be over the supporting box", "[isOn]") {
  // Table spans x in [-0.6, 0.6]. A box overhanging with its centre still over the table is
  // on it; one whose centre is past the edge is not.
  RelationHarness<IsOn> h{table().box("PLANK", {0.6, 0.1, 0.02}).at({0.55, 0, 0.76}).build()};
  CHECK(h.facts().contains({"PLANK", "isOn", "TABLE"}));
  h.move("PLANK", {0.6, 0, 0.76});  // centre exactly on the edge: still over it
  h.step();
  CHECK(h.facts().contains({"PLANK", "isOn", "TABLE"}));
  h.move("PLANK", {0.65, 0, 0.76});
  CHECK(h.step().removed({"PLANK", "isOn", "TABLE"}));
}

TEST_CASE("an object beside the table at table height is not on it", "[isOn]") {
  RelationHarness<IsOn> h{table().box("CHAIR_SEAT", {0.4, 0.4, 0.05}).at({0.9, 0, 0.725}).build()};
  CHECK(h.facts().empty());
}

TEST_CASE("stacks: each object is on the one just below it only", "[isOn]") {
  RelationHarness<IsOn> h{table()
                              .box("GREY_BOX", {0.1, 0.1, 0.1}).at({0, 0, 0.80})
                              .box("ORANGE_BOX", {0.06, 0.06, 0.06}).at({0, 0, 0.88})
                              .build()};
  CHECK_THAT(h.facts(), HasFact({"GREY_BOX", "isOn", "TABLE"}));
  CHECK_THAT(h.facts(), HasFact({"ORANGE_BOX", "isOn", "GREY_BOX"}));
  CHECK_THAT(h.facts(), !HasFact({"ORANGE_BOX", "isOn", "TABLE"}));
  CHECK(h.facts().size() == 2);
}

TEST_CASE("rotation: the world-aligned box of a tilted object decides", "[isOn]") {
  // A 0.2 x 0.2 x 0.02 tile rotated 45 degrees about z still lies flat: on the table.
  RelationHarness<IsOn> h{table().box("TILE", {0.2, 0.2, 0.02}).at({0, 0, 0.76}).rotated({0, 0, 45}).build()};
  CHECK(h.facts().contains({"TILE", "isOn", "TABLE"}));
  // Stood on its edge (rolled 90 degrees) at the same centre, its bottom sinks 0.09 into
  // the table: no longer resting on it.
  h.move("TILE", {0, 0, 0.76}, {90, 0, 0});
  CHECK(h.step().removed({"TILE", "isOn", "TABLE"}));
  // Lifted so that its new bottom touches the top, it rests on it again.
  h.move("TILE", {0, 0, 0.85}, {90, 0, 0});
  CHECK(h.step().added({"TILE", "isOn", "TABLE"}));
}

TEST_CASE("furniture can be on furniture - and cylinders and meshes follow their boxes", "[isOn]") {
  RelationHarness<IsOn> h{table()
                              .box("SHELF", {0.3, 0.3, 0.3}).at({-0.3, 0, 0.90}).furniture()
                              .cylinder("CAN", 0.03, 0.12).at({-0.3, 0, 1.11})
                              .build()};
  CHECK(h.facts().contains({"SHELF", "isOn", "TABLE"}));
  CHECK(h.facts().contains({"CAN", "isOn", "SHELF"}));
}

TEST_CASE("isOn evaluates only pairs near enough to touch", "[isOn][locality]") {
  RelationHarness<IsOn> h{table()
                              .box("A", {0.1, 0.1, 0.1}).at({-0.5, 0, 0.8})
                              .box("B", {0.1, 0.1, 0.1}).at({0.5, 0, 0.8})
                              .build()};
  h.move("A", {-0.4, 0, 0.8});
  h.step();
  CHECK(h.lastEvaluations() == 2);  // A on the table and the table on A; B is far
  h.move("A", {0.5, 0, 0.9});       // onto B
  h.step();
  CHECK(h.facts().contains({"A", "isOn", "B"}));
  CHECK(h.lastEvaluations() == 3);  // A and B both ways; A and the table, to withdraw A isOn TABLE
  h.move("A", {-0.5, 0, 0.8});  // away again: what A and B stated goes
  h.step();
  CHECK_FALSE(h.facts().contains({"A", "isOn", "B"}));
  CHECK(h.facts().contains({"A", "isOn", "TABLE"}));
  CHECK(h.contractViolations().empty());
}

TEST_CASE("isOn keeps its contract under random motion", "[isOn][contract]") {
  RelationHarness<IsOn> h{table()
                              .box("A", {0.1, 0.1, 0.1}).at({0, 0, 0.8})
                              .box("B", {0.1, 0.1, 0.1}).at({0, 0, 0.9})
                              .cylinder("C", 0.05, 0.1).at({0.3, 0, 0.8})
                              .build()};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-0.3, 0.3), z(0.78, 1.0);
  for (int i = 0; i < 50; ++i) {
    const char* ids[] = {"A", "B", "C"};
    h.move(ids[i % 3], {xy(rng), xy(rng), z(rng)});
    h.step();
    // Of the 2 x 3 ordered pairs involving the moved object, only those near enough to touch
    // (or that touched before) are evaluated: the rest cannot rest on one another.
    REQUIRE(h.lastEvaluations() <= 6);
    REQUIRE(h.contractViolations().empty());
  }
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::IsOn)

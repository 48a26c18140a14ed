#include "is_next_to.hpp"

#include <catch2/catch.hpp>
#include <random>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::IsNextTo;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;

namespace {
// Two 0.2 m tall bottles (largest dimension 0.2: reach 0.1) whose boxes are `gap` apart in x.
vantage::sdk::testing::SceneSpec bottles(double gap) {
  return SceneBuilder{}
      .cylinder("B1", 0.04, 0.2).at({0, 0, 0.85})
      .cylinder("B2", 0.04, 0.2).at({0.08 + gap, 0, 0.85})
      .build();
}
bool nextTo(const vantage::sdk::testing::HarnessBase& h, const std::string& a, const std::string& b) {
  return h.facts().contains({a, "isNextTo", b}) || h.facts().contains({b, "isNextTo", a});
}
}  // namespace

TEST_CASE("closer than half the largest dimension is next to - farther is not", "[isNextTo]") {
  CHECK(nextTo(RelationHarness<IsNextTo>{bottles(0.05)}, "B1", "B2"));
  CHECK(nextTo(RelationHarness<IsNextTo>{bottles(0.099)}, "B1", "B2"));
  CHECK_FALSE(nextTo(RelationHarness<IsNextTo>{bottles(0.101)}, "B1", "B2"));
  CHECK(nextTo(RelationHarness<IsNextTo>{bottles(0.0)}, "B1", "B2"));  // touching
}

TEST_CASE("the reach scales with size: houses are next to each other farther apart", "[isNextTo]") {
  // Two 10 m houses 4 m apart are next to each other; two bottles 4 cm... 0.15 m apart are not.
  RelationHarness<IsNextTo> houses{SceneBuilder{}
                                       .box("HOUSE1", {10, 10, 8}).at({0, 0, 4})
                                       .box("HOUSE2", {10, 10, 8}).at({14, 0, 4})
                                       .build()};
  CHECK(nextTo(houses, "HOUSE1", "HOUSE2"));
  CHECK_FALSE(nextTo(RelationHarness<IsNextTo>{bottles(0.15)}, "B1", "B2"));
}

TEST_CASE("either object's reach suffices: a bottle near a big box", "[isNextTo]") {
  // The bottle's reach is 0.1 m, the box's is 0.5 m: 0.3 m apart they are next to each other.
  RelationHarness<IsNextTo> h{SceneBuilder{}
                                  .cylinder("BOTTLE", 0.04, 0.2).at({0, 0, 0.1})
                                  .box("BOX", {1.0, 1.0, 1.0}).at({0.04 + 0.3 + 0.5, 0, 0.5})
                                  .build()};
  CHECK(nextTo(h, "BOTTLE", "BOX"));
}

TEST_CASE("stated once per pair - the knowledge base makes it symmetric", "[isNextTo]") {
  RelationHarness<IsNextTo> h{bottles(0.05)};
  CHECK(h.facts().size() == 1);
  CHECK(h.facts().contains({"B1", "isNextTo", "B2"}));  // subject is the smaller id
}

TEST_CASE("not stated with furniture", "[isNextTo]") {
  RelationHarness<IsNextTo> h{SceneBuilder{}
                                  .box("TABLE", {1.2, 0.8, 0.05}).at({0, 0, 0.725}).furniture()
                                  .cylinder("B1", 0.04, 0.2).at({0.65, 0, 0.7})
                                  .build()};
  CHECK(h.facts().empty());
}

TEST_CASE("not stated for pairs related by isOn or isIn", "[isNextTo]") {
  RelationHarness<IsNextTo> h{SceneBuilder{}
                                  .box("BOOK", {0.2, 0.15, 0.04}).at({0, 0, 0.77})
                                  .cylinder("CUP", 0.04, 0.1).at({0, 0, 0.84})   // on the book
                                  .box("CRATE", {0.3, 0.3, 0.3}).at({0.5, 0, 0.9})
                                  .sphere("BALL", 0.04).at({0.5, 0, 0.85})        // in the crate
                                  .build()};
  CHECK_FALSE(nextTo(h, "CUP", "BOOK"));
  CHECK_FALSE(nextTo(h, "BALL", "CRATE"));
  // Slid off the book to its side, the cup becomes next to it.
  h.move("CUP", {0, 0.15, 0.80});
  CHECK(h.step().added({"BOOK", "isNextTo", "CUP"}));
}

TEST_CASE("moving apart removes it - moving either object re-evaluates the pair", "[isNextTo]") {
  RelationHarness<IsNextTo> h{bottles(0.05)};
  h.move("B2", {1.0, 0, 0.85});
  CHECK(h.step().removed({"B1", "isNextTo", "B2"}));
  h.move("B1", {0.95, 0, 0.85});
  CHECK(h.step().added({"B1", "isNextTo", "B2"}));
  CHECK(h.lastEvaluations() == 1);  // one unordered pair
}

TEST_CASE("isNextTo keeps its contract under random motion", "[isNextTo][contract]") {
  SceneBuilder b;
  for (int i = 0; i < 5; ++i) b.box("O" + std::to_string(i), {0.1, 0.05 + 0.02 * i, 0.1}).at({0.2 * i, 0, 0.8});
  RelationHarness<IsNextTo> h{b.build()};
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-0.4, 0.4);
  for (int i = 0; i < 60; ++i) {
    h.move("O" + std::to_string(i % 5), {xy(rng), xy(rng), 0.8}, {0, 0, 90.0 * (i % 3)});
    h.step();
    // Pairs far apart are never evaluated: what is kept must still equal every pair's answer.
    REQUIRE(h.contractViolations().empty());
  }
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::IsNextTo)

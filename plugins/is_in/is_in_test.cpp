#include "is_in.hpp"

#include <catch2/catch.hpp>

#include <random>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::IsIn;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;

namespace {
// A 0.3 m crate centred at z = 0.9.
SceneBuilder crate() { return SceneBuilder{}.box("CRATE", {0.3, 0.3, 0.3}).at({0, 0, 0.9}); }
}  // namespace

TEST_CASE("an object wholly inside a box is in it", "[isIn]") {
  RelationHarness<IsIn> h{crate().sphere("BALL", 0.05).at({0.05, 0, 0.85}).build()};
  CHECK(h.facts().contains({"BALL", "isIn", "CRATE", ""}));
  CHECK_FALSE(h.facts().contains({"CRATE", "isIn", "BALL"}));
  CHECK(h.contractViolations().empty());
}

TEST_CASE("tolerance: sticking out by less than it counts - by more does not", "[isIn]") {
  // The crate spans x in [-0.15, 0.15]; a 0.1 box centred at x puts its side at x + 0.05.
  auto inside_at = [](double x) {
    RelationHarness<IsIn> h{crate().box("BOX", {0.1, 0.1, 0.1}).at({x, 0, 0.9}).build()};
    return h.facts().contains({"BOX", "isIn", "CRATE"});
  };
  CHECK(inside_at(0.10));    // flush with the wall
  CHECK(inside_at(0.109));   // 9 mm out, tolerance 10 mm
  CHECK_FALSE(inside_at(0.111));
}

TEST_CASE("a larger tolerance takes in more", "[isIn]") {
  auto scene = crate().box("BOX", {0.1, 0.1, 0.1}).at({0.13, 0, 0.9}).build();
  CHECK(RelationHarness<IsIn>{scene}.facts().empty());
  CHECK(RelationHarness<IsIn>{scene, {{"containment_tolerance", 0.05}}}.facts().size() == 1);
}

TEST_CASE("two equal boxes are not in each other", "[isIn]") {
  RelationHarness<IsIn> h{crate().box("TWIN", {0.3, 0.3, 0.3}).at({0, 0, 0.9}).build()};
  CHECK(h.facts().empty());
}

TEST_CASE("taking the object out removes the fact - putting it back adds it", "[isIn]") {
  RelationHarness<IsIn> h{crate().sphere("BALL", 0.05).at({0, 0, 0.85}).build()};
  h.move("BALL", {0.5, 0, 0.85});
  CHECK(h.step().removed({"BALL", "isIn", "CRATE"}));
  h.move("BALL", {0, 0.05, 0.85});
  CHECK(h.step().added({"BALL", "isIn", "CRATE"}));
}

TEST_CASE("rotating the container changes its world-aligned box", "[isIn]") {
  // A long thin box fits along a long crate, and no longer once the crate turns 90 degrees.
  RelationHarness<IsIn> h{SceneBuilder{}
                              .box("TRAY", {0.6, 0.2, 0.2}).at({0, 0, 0.9})
                              .box("PEN", {0.5, 0.02, 0.02}).at({0, 0, 0.9})
                              .build()};
  CHECK(h.facts().contains({"PEN", "isIn", "TRAY"}));
  h.move("TRAY", {0, 0, 0.9}, {0, 0, 90});
  CHECK(h.step().removed({"PEN", "isIn", "TRAY"}));
}

TEST_CASE("nesting: a ball in a box in a crate is in both", "[isIn]") {
  RelationHarness<IsIn> h{crate()
                              .box("BOX", {0.2, 0.2, 0.2}).at({0, 0, 0.85})
                              .sphere("BALL", 0.03).at({0, 0, 0.8})
                              .build()};
  CHECK(h.facts().contains({"BOX", "isIn", "CRATE"}));
  CHECK(h.facts().contains({"BALL", "isIn", "BOX"}));
  CHECK(h.facts().contains({"BALL", "isIn", "CRATE"}));
  h.remove("BOX");
  const auto delta = h.step();
  CHECK(delta.removed({"BOX", "isIn", "CRATE"}));
  CHECK(delta.removed({"BALL", "isIn", "BOX"}));
  CHECK(h.facts().size() == 1);
  CHECK(h.contractViolations().empty());
}

TEST_CASE("isIn keeps its contract under random motion, pairs far apart never evaluated", "[isIn][contract]") {
  RelationHarness<IsIn> h{crate()
                              .box("BOX", {0.2, 0.2, 0.2}).at({0, 0, 0.85})
                              .sphere("BALL", 0.03).at({0, 0, 0.8})
                              .sphere("MARBLE", 0.01).at({0.6, 0, 0.8})
                              .build()};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-0.5, 0.5), z(0.78, 0.95);
  const char* ids[] = {"BOX", "BALL", "MARBLE"};
  for (int i = 0; i < 60; ++i) {
    h.move(ids[i % 3], {xy(rng), xy(rng), z(rng)});
    h.step();
    REQUIRE(h.lastEvaluations() <= 6);
    REQUIRE(h.contractViolations().empty());
  }
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::IsIn)

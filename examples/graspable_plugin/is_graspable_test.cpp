#include <catch2/catch.hpp>
#include <vantage/sdk/testing/contract.hpp>
#include <vantage/sdk/testing/harness.hpp>

#include "is_graspable.hpp"

using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;

TEST_CASE("a cup fits a human hand and a gripper - a 9 cm box only the hand") {
  RelationHarness<IsGraspable> h{SceneBuilder{}
                                     .human("ACHILE").at({1, 0, 0})
                                     .robot("JIDO").at({-1, 0, 0})
                                     .cylinder("CUP", 0.035, 0.1).at({0, 0, 0.8})
                                     .box("BOX", {0.09, 0.2, 0.1}).at({0.3, 0, 0.8})
                                     .box("TABLE", {1.2, 0.8, 0.05}).at({0, 0, 0.725}).furniture()
                                     .build()};
  CHECK(h.facts().contains({"CUP", "isGraspable", "true", "ACHILE"}));
  CHECK(h.facts().contains({"CUP", "isGraspable", "true", "JIDO"}));
  CHECK(h.facts().contains({"BOX", "isGraspable", "true", "ACHILE"}));
  CHECK_FALSE(h.facts().contains({"BOX", "isGraspable", "true", "JIDO"}));
  CHECK(h.facts().count("isGraspable") == 3);  // never the table
}

TEST_CASE("turning the box changes nothing for the narrowest side, the harness contract holds") {
  RelationHarness<IsGraspable> h{
      SceneBuilder{}.robot("JIDO").at({-1, 0, 0}).box("BOX", {0.07, 0.2, 0.1}).at({0.3, 0, 0.8}).build()};
  h.move("BOX", {0.3, 0, 0.8}, {0, 0, 90});
  CHECK(h.step().empty());
  h.move("BOX", {0.3, 0, 0.8}, {0, 0, 45});  // diagonal: its box grows past the gripper
  CHECK(h.step().removed({"BOX", "isGraspable", "true", "JIDO"}));
  CHECK(h.contractViolations().empty());
}

VANTAGE_RELATION_CONTRACT_TEST(IsGraspable)

#include "looks_at.hpp"

#include <catch2/catch.hpp>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::LooksAt;
using vantage::sdk::Vec3;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;

namespace {
// Achile at the origin facing +x, his eyes about 1.63 m up; A straight ahead at eye height,
// B 20 degrees to his left (outside the 15 degree half-aperture of his attention), C 10 degrees.
SceneBuilder room() {
  return SceneBuilder{}
      .human("ACHILE").at({0, 0, 0})
      .box("A", {0.1, 0.1, 0.1}).at({1.5, 0, 1.63})
      .box("B", {0.1, 0.1, 0.1}).at({1.5, 1.5 * std::tan(20 * M_PI / 180), 1.63})
      .box("C", {0.1, 0.1, 0.1}).at({1.5, 1.5 * std::tan(10 * M_PI / 180), 1.63});
}
}  // namespace

TEST_CASE("looksAt holds only inside the 30 degree field of attention", "[looksAt]") {
  RelationHarness<LooksAt> h{room().build()};
  CHECK(h.facts().contains({"ACHILE", "looksAt", "A", "ACHILE"}));
  CHECK(h.facts().contains({"ACHILE", "looksAt", "C"}));
  CHECK_FALSE(h.facts().contains({"ACHILE", "looksAt", "B"}));  // seen, but not attended
  CHECK(h.facts().size() == 2);
  CHECK(h.contractViolations().empty());
}

TEST_CASE("turning the gaze towards a target moves the attention with it", "[looksAt]") {
  RelationHarness<LooksAt> h{room().build()};
  h.gaze("ACHILE", Vec3{1.5, 1.5 * std::tan(20 * M_PI / 180), 1.63});  // at B
  const auto d = h.step();
  CHECK(d.added({"ACHILE", "looksAt", "B"}));
  CHECK(d.removed({"ACHILE", "looksAt", "A"}));
  CHECK_FALSE(d.removed({"ACHILE", "looksAt", "C"}));  // 10 degrees from B too
  h.gaze("ACHILE", std::nullopt);  // back to straight ahead
  CHECK(h.step().added({"ACHILE", "looksAt", "A"}));
}

TEST_CASE("a large object barely entering the attention cone is not looked at", "[looksAt]") {
  // A 2 m wall whose corner pokes into the cone: only a small share of it is attended.
  RelationHarness<LooksAt> h{SceneBuilder{}
                                 .human("ACHILE").at({0, 0, 0})
                                 .box("WALL", {0.1, 2.0, 2.0}).at({2, 1.3, 1.63})
                                 .build()};
  CHECK(h.facts().empty());
}

TEST_CASE("an occluded object in the cone is not looked at", "[looksAt]") {
  RelationHarness<LooksAt> h{room().box("SCREEN", {0.02, 0.4, 0.4}).at({0.8, 0, 1.63}).build()};
  CHECK_FALSE(h.facts().contains({"ACHILE", "looksAt", "A"}));
  CHECK(h.facts().contains({"ACHILE", "looksAt", "SCREEN"}));
}

TEST_CASE("a robot attends its camera's foa rectangle", "[looksAt]") {
  RelationHarness<LooksAt> h{SceneBuilder{}
                                 .robot("JIDO").at({0, 0, 0})  // bare sensor: camera 1 m up, foa 30 x 30
                                 .box("IN", {0.1, 0.1, 0.1}).at({2, 0.4, 1})     // 11 deg
                                 .box("OUT", {0.1, 0.1, 0.1}).at({2, 0.8, 1})    // 22 deg
                                 .build()};
  CHECK(h.facts().contains({"JIDO", "looksAt", "IN"}));
  CHECK_FALSE(h.facts().contains({"JIDO", "looksAt", "OUT"}));
}

TEST_CASE("furniture is not looked at unless the deployment says so", "[looksAt]") {
  auto scene = SceneBuilder{}
                   .human("ACHILE").at({0, 0, 0})
                   .box("SHELF", {0.1, 0.3, 0.3}).at({1.5, 0, 1.63}).furniture()
                   .build();
  CHECK(RelationHarness<LooksAt>{scene}.facts().empty());
  CHECK(RelationHarness<LooksAt>{scene, {{"furniture", 1}}}.facts().contains({"ACHILE", "looksAt", "SHELF"}));
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::LooksAt)

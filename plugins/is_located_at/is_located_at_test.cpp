#include "is_located_at.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::IsLocatedAt;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;

namespace {
// ACHILE at the origin facing +x, and a cup at `bearing` degrees, `distance` metres away.
vantage::sdk::testing::SceneSpec cupAt(double bearing_deg, double distance) {
  const double a = bearing_deg * M_PI / 180.0;
  return SceneBuilder{}
      .human("ACHILE").at({0, 0, 0})
      .cylinder("CUP", 0.04, 0.1).at({distance * std::cos(a), distance * std::sin(a), 0.8})
      .build();
}
std::string sectorOf(double bearing_deg, std::map<std::string, double> params = {}) {
  RelationHarness<IsLocatedAt> h{cupAt(bearing_deg, 0.8), params};
  const auto facts = h.facts();
  for (const auto& f : facts.all())
    if (f.predicate == "isLocatedAt") return f.object;
  return "";
}
}  // namespace

TEST_CASE("four sectors around the agent's heading", "[isLocatedAt]") {
  CHECK(sectorOf(0) == "front");
  CHECK(sectorOf(90) == "left");
  CHECK(sectorOf(180) == "back");
  CHECK(sectorOf(-90) == "right");
}

TEST_CASE("sector boundaries: each boundary belongs to the sector counter-clockwise of it", "[isLocatedAt]") {
  CHECK(sectorOf(44.9) == "front");
  CHECK(sectorOf(45.0) == "left");
  CHECK(sectorOf(-44.9) == "front");
  CHECK(sectorOf(-45.1) == "right");
  CHECK(sectorOf(134.9) == "left");
  CHECK(sectorOf(135.1) == "back");
  CHECK(sectorOf(-134.9) == "right");
  CHECK(sectorOf(-135.1) == "back");
}

TEST_CASE("eight sectors", "[isLocatedAt]") {
  const std::map<std::string, double> eight{{"sectors", 8}};
  CHECK(sectorOf(0, eight) == "front");
  CHECK(sectorOf(45, eight) == "front_left");
  CHECK(sectorOf(90, eight) == "left");
  CHECK(sectorOf(-45, eight) == "front_right");
  CHECK(sectorOf(180, eight) == "back");
  CHECK(sectorOf(-135, eight) == "back_right");
  CHECK(sectorOf(22.4, eight) == "front");
  CHECK(sectorOf(22.6, eight) == "front_left");
}

TEST_CASE("a sector count other than 4 or 8 is rejected", "[isLocatedAt]") {
  CHECK_THROWS_WITH((RelationHarness<IsLocatedAt>{cupAt(0, 1), {{"sectors", 6}}}),
                    Catch::Contains("sectors: expected one of 4 | 8"));
}

TEST_CASE("near within the distance - far beyond - by horizontal distance", "[isLocatedAt]") {
  CHECK(RelationHarness<IsLocatedAt>{cupAt(0, 0.99)}.facts().contains({"CUP", "isNear", "ACHILE", "ACHILE"}));
  CHECK(RelationHarness<IsLocatedAt>{cupAt(0, 1.0)}.facts().contains({"CUP", "isNear", "ACHILE"}));
  CHECK(RelationHarness<IsLocatedAt>{cupAt(0, 1.01)}.facts().contains({"CUP", "isFar", "ACHILE"}));
  CHECK(RelationHarness<IsLocatedAt>{cupAt(0, 1.5), {{"near_distance", 2.0}}}.facts().contains(
      {"CUP", "isNear", "ACHILE"}));
}

TEST_CASE("facts are in the agent's own model: each agent has its own front", "[isLocatedAt]") {
  RelationHarness<IsLocatedAt> h{SceneBuilder{}
                                     .human("ACHILE").at({1, 0, 0}).facing(180)
                                     .robot("JIDO").at({-1, 0, 0})
                                     .box("BOX", {0.1, 0.1, 0.1}).at({0, 1.2, 0.8})
                                     .build()};
  // The box is on Jido's left and on Achile's right.
  CHECK(h.facts().contains({"BOX", "isLocatedAt", "left", "JIDO"}));
  CHECK(h.facts().contains({"BOX", "isLocatedAt", "right", "ACHILE"}));
  CHECK_FALSE(h.facts().contains({"BOX", "isLocatedAt", "left", "ACHILE"}));
}

TEST_CASE("turning the agent changes the sector - moving it changes near and far", "[isLocatedAt]") {
  RelationHarness<IsLocatedAt> h{cupAt(0, 0.8)};
  h.move("ACHILE", {0, 0, 0}, {0, 0, 90});  // now facing +y: the cup is on the right
  auto d = h.step();
  CHECK(d.removed({"CUP", "isLocatedAt", "front"}));
  CHECK(d.added({"CUP", "isLocatedAt", "right"}));
  h.move("ACHILE", {-1, 0, 0}, {0, 0, 90});
  d = h.step();
  CHECK(d.removed({"CUP", "isNear", "ACHILE"}));
  CHECK(d.added({"CUP", "isFar", "ACHILE"}));
}

TEST_CASE("an object right above the agent's base has no sector", "[isLocatedAt]") {
  RelationHarness<IsLocatedAt> h{cupAt(0, 0.0)};
  CHECK(h.facts().contains({"CUP", "isNear", "ACHILE"}));
  CHECK(h.facts().count("isLocatedAt") == 0);
}

TEST_CASE("a gaze change does not re-evaluate locations", "[isLocatedAt]") {
  RelationHarness<IsLocatedAt> h{cupAt(0, 0.8)};
  h.gaze("ACHILE", vantage::sdk::Vec3{0, 1, 1});
  CHECK(h.step().empty());
  CHECK(h.lastEvaluations() == 0);
}

TEST_CASE("isLocatedAt keeps its contract under random motion", "[isLocatedAt][contract]") {
  RelationHarness<IsLocatedAt> h{SceneBuilder{}
                                     .human("ACHILE").at({1, 0, 0}).facing(180)
                                     .robot("JIDO").at({-1, 0, 0})
                                     .box("A", {0.1, 0.1, 0.1}).at({0, 0, 0.8})
                                     .box("B", {0.1, 0.1, 0.1}).at({0.2, 0, 0.8})
                                     .build()};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> xy(-1.5, 1.5), yaw(-180, 180);
  const char* ids[] = {"A", "B", "ACHILE", "JIDO"};
  for (int i = 0; i < 60; ++i) {
    const std::string id = ids[i % 4];
    h.move(id, {xy(rng), xy(rng), id.size() == 1 ? 0.8 : 0.0}, {0, 0, yaw(rng)});
    h.step();
  }
  CHECK(h.contractViolations().empty());
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::IsLocatedAt)

#include "points_at.hpp"

#include <catch2/catch.hpp>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::PointsAt;
using vantage::sdk::Pointing;
using vantage::sdk::Vec3;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;

namespace {
// Achile (1.75 m) at the origin facing +x; his right shoulder is near (0, -0.2, 1.43). Boxes
// are placed on the line from the shoulder towards kTarget, which the arm follows.
const Vec3 kShoulder(0, -0.2, 1.43), kTarget(3.0, -0.2, 1.0);
Vec3 onLine(double x) { return kShoulder + (kTarget - kShoulder) * (x / kTarget.x()); }

SceneBuilder scene(double small_x, double big_x) {
  return SceneBuilder{}
      .human("ACHILE").at({0, 0, 0})
      .box("SMALL", {0.1, 0.1, 0.1}).at(onLine(small_x))
      .box("BIG", {0.5, 0.5, 0.5}).at(onLine(big_x))
      .box("ASIDE", {0.1, 0.1, 0.1}).at({1.2, 1.2, 1.0});
}
Pointing at(const Vec3& target) { return {"right", target}; }
}  // namespace

TEST_CASE("not pointing: nothing is pointed at", "[pointsAt]") {
  RelationHarness<PointsAt> h{scene(1.2, 2.2).build()};
  CHECK(h.facts().empty());
}

TEST_CASE("a small object in front of a big one: both are pointed at", "[pointsAt]") {
  RelationHarness<PointsAt> h{scene(1.2, 2.2).build()};
  h.point("ACHILE", at(kTarget));
  const auto d = h.step();
  CHECK(d.added({"ACHILE", "pointsAt", "SMALL", "ACHILE"}));
  CHECK(d.added({"ACHILE", "pointsAt", "BIG", "ACHILE"}));
  CHECK_FALSE(h.facts().contains({"ACHILE", "pointsAt", "ASIDE"}));
  CHECK(h.contractViolations().empty());
}

TEST_CASE("a small object hidden behind a big one: only the big one", "[pointsAt]") {
  RelationHarness<PointsAt> h{scene(2.8, 2.0).build()};
  h.point("ACHILE", at(kTarget));
  h.step();
  CHECK(h.facts().contains({"ACHILE", "pointsAt", "BIG"}));
  CHECK_FALSE(h.facts().contains({"ACHILE", "pointsAt", "SMALL"}));
}

TEST_CASE("pointing elsewhere, or no longer, withdraws the facts", "[pointsAt]") {
  RelationHarness<PointsAt> h{scene(1.2, 2.2).build()};
  h.point("ACHILE", at({1.2, 1.2, 1.0}));
  h.step();
  CHECK(h.facts().contains({"ACHILE", "pointsAt", "ASIDE"}));
  CHECK(h.facts().size() == 1);
  h.point("ACHILE", std::nullopt);
  CHECK(h.step().removed({"ACHILE", "pointsAt", "ASIDE"}));
  CHECK(h.facts().empty());
}

TEST_CASE("the aperture is a parameter", "[pointsAt]") {
  // ASIDE is about 70 degrees off the pointing direction, seen from the hand: outside the
  // default 30 degree cone, inside a 160 degree one. A 4 degree cone holds too little of
  // either box on the line for the cone to count: only the axis rule holds, for the first box
  // the axis meets.
  RelationHarness<PointsAt> wide{scene(1.2, 2.2).build(), {{"aperture", 160}}};
  wide.point("ACHILE", at(kTarget));
  wide.step();
  CHECK(wide.facts().contains({"ACHILE", "pointsAt", "ASIDE"}));
  RelationHarness<PointsAt> narrow{scene(1.2, 2.2).build(), {{"aperture", 4}}};
  narrow.point("ACHILE", at(kTarget));
  narrow.step();
  CHECK(narrow.facts().size() == 1);
  CHECK(narrow.facts().contains({"ACHILE", "pointsAt", "SMALL"}));
}

TEST_CASE("what the finger's axis meets is pointed at, however close, and the cone decides off the axis", "[pointsAt]") {
  // A bowl 20 cm past the fingertip: the 30 degree cone covers a small part of it, and the
  // axis meets it. From 1.2 m it holds too. A box beside the axis, as close, is not.
  RelationHarness<PointsAt> h{SceneBuilder{}
                                  .human("ACHILE").at({0, 0, 0})
                                  .cylinder("BOWL", 0.09, 0.07).at({0.85, -0.2, 1.05})
                                  .box("ASIDE", {0.1, 0.1, 0.1}).at({0.75, 0.15, 1.05})
                                  .build()};
  h.point("ACHILE", at({0.85, -0.2, 1.05}));
  h.step();
  CHECK(h.facts().contains({"ACHILE", "pointsAt", "BOWL"}));
  CHECK_FALSE(h.facts().contains({"ACHILE", "pointsAt", "ASIDE"}));
  bool on_axis = false;
  for (const auto& f : h.facts().all())
    if (f.object == "BOWL")
      for (const auto& [k, v] : f.measurement)
        if (k == "on_axis") on_axis = std::get<bool>(v);
  CHECK(on_axis);
  h.move("BOWL", {1.8, -0.2, 1.0});
  h.point("ACHILE", at({1.8, -0.2, 1.0}));
  h.step();
  CHECK(h.facts().contains({"ACHILE", "pointsAt", "BOWL"}));
  CHECK(h.contractViolations().empty());
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::PointsAt)

#include "sees.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/contract.hpp>

using vantage::plugins::Sees;
using vantage::sdk::testing::HarnessBase;
using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;

namespace {
// A bare robot sensor at the origin: its camera 1 m up, looking along +x, 60 x 45 degrees.
SceneBuilder camera() { return SceneBuilder{}.robot("JIDO").at({0, 0, 0}); }

struct Seen {
  bool visible = false;
  double ratio = -1, in_field = -1;
  std::string reason;
  std::vector<std::string> occluders;
};

Seen seen(const HarnessBase& h, const std::string& object, const std::string& agent = "JIDO") {
  const auto facts = h.facts();
  Seen s;
  for (const auto& f : facts.all()) {
    if (f.subject != object || f.predicate != "isVisible" || f.model != agent) continue;
    s.visible = f.object == "true";
    for (const auto& [key, value] : f.measurement) {
      if (key == "ratio") s.ratio = std::get<double>(value);
      if (key == "in_field") s.in_field = std::get<double>(value);
      if (key == "reason") s.reason = std::get<std::string>(value);
      if (key == "occluders") s.occluders = std::get<std::vector<std::string>>(value);
    }
  }
  return s;
}
}  // namespace

TEST_CASE("an object in plain view is seen with ratio 1", "[sees]") {
  RelationHarness<Sees> h{camera().box("BOX", {0.2, 0.2, 0.2}).at({2, 0, 1}).build()};
  const Seen s = seen(h, "BOX");
  CHECK(s.visible);
  CHECK(s.ratio == Approx(1.0));
  CHECK(s.reason == "seen");
  CHECK(s.occluders.empty());
  CHECK(h.contractViolations().empty());
}

TEST_CASE("a box half hidden behind a wall has ratio 0.5 and sees flips at the threshold", "[sees]") {
  // The wall's edge at y = 0 lies on the line from the camera to the box's centre.
  auto scene = camera()
                   .box("BOX", {0.2, 0.2, 0.2}).at({2, 0, 1})
                   .box("WALL", {0.05, 2.0, 2.0}).at({1, -1.0, 1}).furniture()
                   .build();
  RelationHarness<Sees> h{scene};
  const Seen s = seen(h, "BOX");
  CHECK(s.ratio == Approx(0.5).margin(0.05));
  CHECK(s.occluders == std::vector<std::string>{"WALL"});
  CHECK(seen(RelationHarness<Sees>{scene, {{"threshold", 0.45}}}, "BOX").visible);
  CHECK_FALSE(seen(RelationHarness<Sees>{scene, {{"threshold", 0.55}}}, "BOX").visible);
  // Sliding the wall across the line of sight turns the default answer.
  h.move("WALL", {1, -1.02, 1});  // hides less than half
  h.step();
  CHECK(seen(h, "BOX").visible);
  CHECK(seen(h, "BOX").reason == "seen");
  h.move("WALL", {1, -0.98, 1});  // hides more than half
  const auto d = h.step();
  CHECK(d.removed({"BOX", "isVisible", "true", "JIDO"}));  // a change of value: remove, then add
  CHECK(d.added({"BOX", "isVisible", "false", "JIDO"}));
  CHECK(seen(h, "BOX").reason == "occluded");
  CHECK(h.contractViolations().empty());
}

TEST_CASE("the field of view: behind, above the vertical field, straddling the edge", "[sees]") {
  RelationHarness<Sees> h{camera()
                              .box("BEHIND", {0.2, 0.2, 0.2}).at({-2, 0, 1})
                              .box("ABOVE", {0.2, 0.2, 0.2}).at({2, 0, 3})            // 45 deg up, field 22.5
                              .box("EDGE", {0.2, 0.2, 0.2}).at({2, 2 * std::tan(M_PI / 6), 1})  // on the 30 deg edge
                              .build()};
  for (const char* id : {"BEHIND", "ABOVE"}) {
    const Seen s = seen(h, id);
    INFO(id);
    CHECK_FALSE(s.visible);
    CHECK(s.in_field == 0.0);
    CHECK(s.reason == "out_of_field");
  }
  const Seen edge = seen(h, "EDGE");
  CHECK(edge.in_field == Approx(0.5).margin(0.05));
  CHECK(edge.ratio == Approx(0.5).margin(0.05));
}

TEST_CASE("a small far object gets the same ratio as a large near one in the same configuration", "[sees]") {
  // A sphere seen from the camera, a wall whose edge plane passes through the eye at 0.4 of
  // the sphere's angular radius below its centre: the wall hides the disk's segment beyond
  // that line, (acos(0.4) - 0.4 sqrt(0.84)) / pi = 25.2% of it, at any size and distance.
  auto ratio = [](double radius, double distance) {
    const double alpha = std::asin(radius / distance);
    const double wall_x = 0.5 * distance;
    const double edge_y = -std::tan(0.4 * alpha) * wall_x;
    RelationHarness<Sees> h{camera()
                                .sphere("T", radius).at({distance, 0, 1})
                                .box("WALL", {0.001, 1.0, 1.0}).at({wall_x, edge_y - 0.5, 1}).furniture()
                                .build()};
    return seen(h, "T").ratio;
  };
  const double expected = 1.0 - (std::acos(0.4) - 0.4 * std::sqrt(0.84)) / M_PI;
  const double small_far = ratio(0.01, 4.0), large_near = ratio(0.25, 0.8);
  CHECK(small_far == Approx(expected).margin(0.01));
  CHECK(large_near == Approx(expected).margin(0.01));
  CHECK(small_far == Approx(large_near).margin(0.01));
}

TEST_CASE("other agents' bodies occlude, and are named as occluders", "[sees]") {
  RelationHarness<Sees> h{camera()
                              .human("ACHILE", 1.75).at({1.2, 0, 0}).facing(180)
                              .box("CUP", {0.1, 0.1, 0.1}).at({2.2, 0, 1.0})
                              .build()};
  const Seen s = seen(h, "CUP");
  CHECK_FALSE(s.visible);
  CHECK(s.occluders == std::vector<std::string>{"ACHILE"});
  h.move("ACHILE", {1.2, 1.0, 0}, {0, 0, 180});  // steps aside
  CHECK(h.step().added({"CUP", "isVisible", "true", "JIDO"}));
  // Achile, facing the camera, sees the camera's side of the room: the cup is behind him.
  CHECK_FALSE(seen(h, "CUP", "ACHILE").visible);
  CHECK(seen(h, "CUP", "ACHILE").reason == "out_of_field");
}

TEST_CASE("a human sees 180 degrees around the gaze, which follows the gaze target", "[sees]") {
  RelationHarness<Sees> h{SceneBuilder{}
                              .human("ACHILE").at({0, 0, 0})
                              .box("LEFT", {0.1, 0.1, 0.1}).at({0.1, 1.5, 1.0})     // 86 deg to the left
                              .box("BEHIND", {0.1, 0.1, 0.1}).at({-1.5, 0, 1.0})
                              .build()};
  CHECK(seen(h, "LEFT", "ACHILE").visible);
  CHECK_FALSE(seen(h, "BEHIND", "ACHILE").visible);
  h.gaze("ACHILE", vantage::sdk::Vec3{-1.5, 1.5, 1.5});  // looks back over his left shoulder
  h.step();
  CHECK(seen(h, "BEHIND", "ACHILE").visible);
  CHECK(h.contractViolations().empty());
}

TEST_CASE("an object moving far from every line of sight re-evaluates only its own pairs", "[sees][scheduling]") {
  SceneBuilder b = camera().human("ACHILE").at({3, 0, 0}).facing(180);
  for (int i = 0; i < 8; ++i) b.box("O" + std::to_string(i), {0.1, 0.1, 0.1}).at({1.5, -0.6 + 0.15 * i, 0.8});
  b.box("FAR", {0.1, 0.1, 0.1}).at({1.5, 5, 0.8});
  RelationHarness<Sees> h{b.build()};
  h.move("FAR", {1.0, 6, 0.8});
  h.step();
  CHECK(h.lastEvaluations() == 2);  // FAR with each agent
  h.move("O3", {1.5, -0.15, 0.9});  // among the others: it may hide some of them
  h.step();
  CHECK(h.lastEvaluations() > 2);
  CHECK(h.lastEvaluations() < 18);  // but not every pair
  CHECK(h.contractViolations().empty());
}

TEST_CASE("sees keeps its contract under random motion of objects, agents and gaze", "[sees][contract]") {
  RelationHarness<Sees> h{camera()
                              .human("ACHILE").at({2.5, 0, 0}).facing(180)
                              .box("A", {0.2, 0.2, 0.2}).at({1, 0, 1})
                              .box("B", {0.3, 0.05, 0.5}).at({1.5, 0.2, 1})
                              .cylinder("C", 0.05, 0.3).at({2, -0.2, 1})
                              .sphere("D", 0.1).at({0.8, 0.3, 1.2})
                              .build()};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(0.5, 2.2), y(-0.6, 0.6), z(0.6, 1.4), yaw(-180, 180);
  const char* objects[] = {"A", "B", "C", "D"};
  for (int i = 0; i < 40; ++i) {
    if (i % 5 == 4) h.gaze("ACHILE", vantage::sdk::Vec3{x(rng), y(rng), z(rng)});
    else if (i % 7 == 6) h.move("ACHILE", {2.5, y(rng), 0}, {0, 0, 180 + 0.2 * yaw(rng)});
    else h.move(objects[i % 4], {x(rng), y(rng), z(rng)}, {0, 0, yaw(rng)});
    h.step();
  }
  CHECK(h.contractViolations().empty());
}

VANTAGE_RELATION_CONTRACT_TEST(vantage::plugins::Sees)

// Geometry queries offered to plugins: exact distances between shapes (FCL), and
// world-aligned boxes of rotated shapes and meshes.
#include <catch2/catch.hpp>
#include <vantage/sdk/testing/harness.hpp>
#include <vantage/sdk/testing/matchers.hpp>

#include <cmath>

using vantage::sdk::testing::RelationHarness;
using vantage::sdk::testing::SceneBuilder;
namespace sdk = vantage::sdk;

namespace {
// States `A isWithin B` with the FCL distance as measurement, for every pair closer than 1 m.
class Within final : public sdk::Relation {
 public:
  static sdk::RelationDescriptor describe() {
    sdk::RelationDescriptor d;
    d.name = "within";
    d.version = "1.0.0";
    d.dependencies = {{sdk::Role::Subject, sdk::Aspect::Pose}, {sdk::Role::Subject, sdk::Aspect::Shape},
                      {sdk::Role::Object, sdk::Aspect::Pose},  {sdk::Role::Object, sdk::Aspect::Shape}};
    d.predicates = {"isWithin"};
    return d;
  }
  void evaluate(const sdk::EvaluationContext& c, const sdk::EntityId& a, const sdk::EntityId& b,
                sdk::FactSink& out) const override {
    const double d = c.geometry.distance(a, b);
    if (d < 1.0) out.state({a, "isWithin", b, "", {{"distance", d}}});
  }
};

double distanceOf(const RelationHarness<Within>& h, const std::string& a, const std::string& b) {
  const auto facts = h.facts();
  const sdk::testing::FactPattern within(a, "isWithin", b);
  const sdk::Fact* f = facts.find(within);
  REQUIRE(f);
  return std::get<double>(f->measurement.at(0).second);
}
}  // namespace

TEST_CASE("distances between primitives are exact", "[geometry]") {
  RelationHarness<Within> h{SceneBuilder{}
                                .box("BOX", {0.2, 0.2, 0.2}).at({0, 0, 0})
                                .sphere("BALL", 0.05).at({0.4, 0, 0})
                                .cylinder("CAN", 0.05, 0.2).at({0, 0.5, 0})
                                .build()};
  CHECK(distanceOf(h, "BOX", "BALL") == Approx(0.25).margin(1e-6));
  CHECK(distanceOf(h, "BALL", "BOX") == Approx(0.25).margin(1e-6));
  CHECK(distanceOf(h, "BOX", "CAN") == Approx(0.35).margin(1e-6));
  h.move("BALL", {0.12, 0, 0});  // overlapping: distance 0
  h.step();
  CHECK(distanceOf(h, "BOX", "BALL") == 0.0);
  // A box rotated 45 degrees reaches sqrt(2) * 0.1 along x.
  h.move("BALL", {0.4, 0, 0});
  h.move("BOX", {0, 0, 0}, {0, 0, 45});
  h.step();
  CHECK(distanceOf(h, "BOX", "BALL") == Approx(0.4 - 0.05 - 0.1 * std::sqrt(2.0)).margin(1e-6));
  CHECK(h.contractViolations().empty());
}

TEST_CASE("meshes: loaded with assimp, boxed exactly and measured by their triangles", "[geometry]") {
  // The bowl: 0.18 m across at its rim (z = +0.035), 0.12 m at its base.
  RelationHarness<Within> h{SceneBuilder{}
                                .mesh("BOWL", std::string(VANTAGE_EXAMPLES_DIR) + "/meshes/bowl.obj")
                                .at({0, 0, 0.5})
                                .sphere("BALL", 0.01).at({0.3, 0, 0.535})
                                .build()};
  const sdk::Aabb box = h.scene().box("BOWL");
  CHECK(box.size().x() == Approx(0.18).margin(1e-4));
  CHECK(box.size().z() == Approx(0.07).margin(1e-4));
  CHECK(box.center().z() == Approx(0.5).margin(1e-6));
  CHECK(distanceOf(h, "BOWL", "BALL") == Approx(0.3 - 0.09 - 0.01).margin(1e-3));
  // Tipped over (rolled 90 degrees), the bowl is 0.07 wide in y... and 0.18 tall.
  h.move("BOWL", {0, 0, 0.5}, {90, 0, 0});
  h.step();
  CHECK(h.scene().box("BOWL").size().z() == Approx(0.18).margin(1e-4));
  CHECK(h.scene().box("BOWL").size().y() == Approx(0.07).margin(1e-4));
}

TEST_CASE("world boxes of rotated cylinders are exact", "[geometry]") {
  RelationHarness<Within> h{SceneBuilder{}.cylinder("CAN", 0.05, 0.2).at({0, 0, 0}).rotated({90, 0, 0}).build()};
  const sdk::Aabb box = h.scene().box("CAN");  // lying along y
  CHECK(box.size().x() == Approx(0.1));
  CHECK(box.size().y() == Approx(0.2));
  CHECK(box.size().z() == Approx(0.1));
}

namespace {
// Reads the object's pose without declaring it: the harness's audit must say so.
class Sloppy final : public sdk::Relation {
 public:
  static sdk::RelationDescriptor describe() {
    sdk::RelationDescriptor d = Within::describe();
    d.name = "sloppy";
    d.dependencies = {{sdk::Role::Subject, sdk::Aspect::Pose}};
    return d;
  }
  void evaluate(const sdk::EvaluationContext& c, const sdk::EntityId& a, const sdk::EntityId& b,
                sdk::FactSink& out) const override {
    if ((c.scene.pose(a).translation() - c.scene.pose(b).translation()).norm() < 1.0) out.state({a, "isWithin", b, "", {}});
  }
};
}  // namespace

TEST_CASE("the harness: find on a temporary fact set, and a matcher that prints contract violations", "[harness]") {
  RelationHarness<Within> good{SceneBuilder{}.box("BOX", {0.2, 0.2, 0.2}).at({0, 0, 0}).sphere("BALL", 0.05).at({0.4, 0, 0}).build()};
  const auto found = good.facts().find({"BOX", "isWithin", "BALL"});  // a copy: the set is a temporary
  REQUIRE(found);
  CHECK(found->predicate == "isWithin");
  CHECK_FALSE(good.facts().find({"BALL", "isWithin", "NOTHING"}));
  CHECK_THAT(good.contractViolations(), vantage::sdk::testing::NoContractViolations());

  RelationHarness<Sloppy> sloppy{SceneBuilder{}.box("BOX", {0.2, 0.2, 0.2}).at({0, 0, 0}).sphere("BALL", 0.05).at({0.4, 0, 0}).build()};
  const auto violations = sloppy.contractViolations();
  REQUIRE_FALSE(violations.empty());
  const auto matcher = vantage::sdk::testing::NoContractViolations();
  CHECK_FALSE(matcher.match(violations));
  CHECK(matcher.describe() == "is no contract violation");
  CHECK_THAT(::Catch::Detail::stringify(violations), Catch::Contains("pose"));  // what CHECK_THAT prints
}

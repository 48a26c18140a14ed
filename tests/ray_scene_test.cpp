// The ray scene against exact ray-box intersection: on a floor of boxes spread over many
// chunks, the first hit of each ray (single and in packets) is the nearest box along it,
// before and after boxes move across chunks, are replaced and removed.

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "queries/ray_scene.hpp"
#include "support/ray_ceiling.hpp"
#include "vantage/diagnostics.hpp"
#include "vantage/engine.hpp"
#include "scene_entities.hpp"
#include "world/scene.hpp"

using namespace vantage;
using vantage::core::Entity;
using vantage::testing::boxEntity;

namespace {

// The entry distance of a ray into an axis-aligned box (slab test), or infinity.
double entry(const Vec3& o, const Vec3& d, const sdk::Aabb& b) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < b.min[a] || o[a] > b.max[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double n = (b.min[a] - o[a]) / d[a], f = (b.max[a] - o[a]) / d[a];
    if (n > f) std::swap(n, f);
    t0 = std::max(t0, n);
    t1 = std::min(t1, f);
  }
  return t0 <= t1 ? t0 : std::numeric_limits<double>::infinity();
}

struct Nearest {
  std::string id;
  double distance = std::numeric_limits<double>::infinity();
};

Nearest byHand(const core::Scene& scene, const Vec3& o, const Vec3& d) {
  Nearest n;
  for (const auto& [id, e] : scene.all()) {
    const double t = entry(o, d, e.world_box);
    if (t < n.distance) n = {id, t};
  }
  return n;
}

// Rays from random points above the floor in random directions; each checked against the
// boxes by hand, one at a time and in a packet.
void checkRays(core::RayScene& rays, const core::Scene& scene, std::mt19937& rng, int count) {
  std::uniform_real_distribution<double> where(-60.0, 60.0), up(0.2, 3.0), unit(-1.0, 1.0);
  int hits = 0;
  for (int r = 0; r < count; ++r) {
    // From outside every box (inside one, the first surface is its far face).
    Vec3 o;
    bool inside = true;
    while (inside) {
      o = Vec3(where(rng), where(rng), up(rng));
      inside = false;
      for (const auto& [id, e] : scene.all()) inside = inside || e.world_box.expanded(1e-3).contains(sdk::Aabb{o, o});
    }
    std::vector<Vec3> directions;
    std::vector<std::uint32_t> which;
    for (int k = 0; k < 16; ++k) {
      Vec3 d(unit(rng), unit(rng), 0.3 * unit(rng));
      directions.push_back(d.normalized());
      which.push_back(static_cast<std::uint32_t>(k));
    }
    std::vector<const EntityId*> batch;
    std::vector<float> distances;
    rays.castBatch(o, directions, which, "", {}, batch, &distances);
    for (int k = 0; k < 16; ++k) {
      const Nearest want = byHand(scene, o, directions[k]);
      const auto got = rays.cast(o, directions[k], "", {});
      INFO("ray from " << o.transpose() << " along " << directions[k].transpose());
      if (!std::isfinite(want.distance)) {
        CHECK_FALSE(got);
        CHECK(batch[k] == nullptr);
        continue;
      }
      ++hits;
      REQUIRE(got);
      // Two boxes entered at the same distance (touching faces) may either be the answer.
      CHECK(got->distance == Approx(want.distance).margin(2e-3));
      if (std::abs(got->distance - want.distance) < 2e-3 && *got->entity != want.id)
        CHECK(entry(o, directions[k], scene.entity(*got->entity).world_box) == Approx(want.distance).margin(2e-3));
      REQUIRE(batch[k] != nullptr);
      CHECK(distances[k] == Approx(want.distance).margin(2e-3));
    }
  }
  CHECK(hits > count);  // most rays meet something: the test tests hits, not misses
}

}  // namespace

TEST_CASE("the first hit of a ray is the nearest box along it, across chunks, through moves and removals", "[rays]") {
  std::mt19937 rng(3);
  core::Scene scene;
  std::uniform_real_distribution<double> where(-70.0, 70.0), size(0.1, 2.5), height(0.2, 2.5);
  for (int i = 0; i < 1500; ++i)
    scene.add(boxEntity("B" + std::to_string(i), Vec3(size(rng), size(rng), size(rng)), Vec3(where(rng), where(rng), height(rng))));
  core::RayScene rays;
  rays.sync(scene);
  CHECK(rays.chunks() > 16);  // the floor spans many chunks
  checkRays(rays, scene, rng, 40);

  // Moved far (into other chunks), replaced by other shapes, removed: the rays follow.
  for (int i = 0; i < 1500; i += 5) {
    Pose p = Pose::Identity();
    p.translation() = Vec3(where(rng), where(rng), height(rng));
    scene.setPose("B" + std::to_string(i), p);
  }
  for (int i = 1; i < 1500; i += 9) scene.add(boxEntity("B" + std::to_string(i), Vec3(3.0, 0.2, 1.0), Vec3(where(rng), where(rng), 1.0)));
  for (int i = 2; i < 1500; i += 7) scene.remove("B" + std::to_string(i));
  rays.sync(scene);
  checkRays(rays, scene, rng, 40);

  // Every box gone: no chunk is left, and nothing is hit.
  for (const auto& id : scene.entities()) scene.remove(id);
  rays.sync(scene);
  CHECK(rays.chunks() == 0);
  CHECK_FALSE(rays.cast(Vec3(0, 0, 1), Vec3(1, 0, 0), "", {}));
}

TEST_CASE("the scene's geometry, flattened, is what the ray scene holds, and the raw ceiling casts the window pattern on it",
          "[rays][bench]") {
  Engine engine;
  ObjectSpec crate;
  crate.id = "CRATE";
  crate.shape = sdk::BoxShape{{1, 1, 1}};
  crate.pose = Pose(Eigen::Translation3d(3, 0, 1));
  engine.addObject(crate);
  AgentSpec sensor;  // a robot without a URDF: a bare camera 1 m above its base, looking along +x
  sensor.id = "EYE";
  sensor.kind = EntityKind::Robot;
  engine.addAgent(sensor);
  engine.step(0);
  const SceneGeometry g = Diagnostics(engine).sceneGeometry();
  REQUIRE(g.triangles.size() == 12 * 3);  // the box's 12 triangles: the sensor has no body
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
  for (std::size_t i = 0; i < g.vertices.size(); i += 3) {
    const Vec3 v(g.vertices[i], g.vertices[i + 1], g.vertices[i + 2]);
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  CHECK(lo.isApprox(Vec3(2.5, -0.5, 0.5)));
  CHECK(hi.isApprox(Vec3(3.5, 0.5, 1.5)));
  REQUIRE(g.eyes.size() == 1);
  CHECK(g.eyes[0].pose.translation().isApprox(Vec3(0, 0, 1)));
  REQUIRE(g.objects.size() == 1);

  const support::RayCeiling c = support::measureRayCeiling(g, 1, 20, 1000);
  CHECK(c.triangles == 12);
  CHECK(c.views == 1);  // the crate, in the camera's field
  CHECK(c.rays >= 1000);
  CHECK(c.rays % 400 == 0);  // whole passes of one 20 x 20 window
  CHECK(c.mrays_per_s > 0);
  // Behind the camera, no view: nothing is cast.
  engine.move("CRATE", Pose(Eigen::Translation3d(-3, 0, 1)));
  engine.step(1);
  const support::RayCeiling behind = support::measureRayCeiling(Diagnostics(engine).sceneGeometry(), 1, 20, 1000);
  CHECK(behind.views == 0);
  CHECK(behind.rays == 0);
}

TEST_CASE("the raw ceiling's rays leave the head the eyes sit in: the flattened scene has no looked-through part",
          "[rays][bench]") {
  // A person looks at a ball 3 m ahead. Its eyes are inside its head: with the head in the
  // flat BVH every ray would stop there, and the "ceiling" would time rays that travel 5 cm.
  Engine engine;
  ObjectSpec ball;
  ball.id = "BALL";
  ball.shape = sdk::SphereShape{0.5};
  ball.pose = Pose(Eigen::Translation3d(3, 0, 1.6));
  engine.addObject(ball);
  AgentSpec person;
  person.id = "HUMAN";
  person.kind = EntityKind::Human;
  person.pose = Pose::Identity();
  engine.addAgent(person);
  engine.step(0);
  const SceneGeometry g = Diagnostics(engine).sceneGeometry();
  REQUIRE(g.eyes.size() == 1);
  const Vec3 eye = g.eyes[0].pose.translation();
  for (std::size_t i = 0; i < g.vertices.size(); i += 3)  // nothing within 5 cm of the eyes
    CHECK((Vec3(g.vertices[i], g.vertices[i + 1], g.vertices[i + 2]) - eye).norm() > 0.05);
  const support::RayCeiling c = support::measureRayCeiling(g, 1, 20, 1000);
  REQUIRE(c.views == 1);
  // The window spans the ball's box as its corners project: about 11.6 deg each side of the
  // centre (the box's near face, 2.43 m away, 0.5 m half-width), where the ball's disc spans
  // asin(0.5 / 2.93) = 9.8 deg: the disc fills pi/4 (9.8 / 11.6)^2 = 0.56 of the window. With
  // the head in the scene, every ray would meet it (1.0).
  CHECK(c.met > 0.45);
  CHECK(c.met < 0.65);
}

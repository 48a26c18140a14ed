// The scene's spatial grid against brute force: the neighbours it finds are exactly the
// entities whose boxes meet the region, and the entities it places behind a mover include
// every one occlusion culling would accept, on random scenes with small and large boxes,
// after moves, replacements and removals.

#include <catch2/catch.hpp>

#include <random>
#include <set>
#include <string>

#include "scheduling/occlusion_culling.hpp"
#include "scene_entities.hpp"
#include "world/scene.hpp"
#include "world/spatial_grid.hpp"

using namespace vantage;
using vantage::core::Entity;
using vantage::testing::boxEntity;
using vantage::testing::humanEntity;

namespace {

// A scene of small objects, a few large ones (over SpatialGrid::kLargest) and two people.
void populate(core::Scene& scene, std::mt19937& rng, int objects) {
  std::uniform_real_distribution<double> where(-12.0, 12.0), height(0.0, 2.0), small(0.02, 1.9), large(2.5, 9.0);
  for (int i = 0; i < objects; ++i) {
    const bool big = i % 25 == 0;
    const Vec3 size = big ? Vec3(large(rng), large(rng), 0.1) : Vec3(small(rng), small(rng), small(rng));
    scene.add(boxEntity("O" + std::to_string(i), size, Vec3(where(rng), where(rng), height(rng))));
  }
  scene.add(humanEntity("ANN", Vec3(-3.0, 0.5, 0.0)));
  scene.add(humanEntity("BOB", Vec3(4.0, -2.0, 0.0)));
}

// Moves some, replaces some with a new shape, removes some: the grid must follow each.
void disturb(core::Scene& scene, std::mt19937& rng, int objects) {
  std::uniform_real_distribution<double> where(-12.0, 12.0), small(0.02, 1.9);
  for (int i = 0; i < objects; i += 7) {
    const std::string id = "O" + std::to_string(i);
    if (!scene.contains(id)) continue;
    Pose p = Pose::Identity();
    p.translation() = Vec3(where(rng), where(rng), 1.0);
    scene.setPose(id, p);
  }
  for (int i = 3; i < objects; i += 11) scene.add(boxEntity("O" + std::to_string(i), Vec3(small(rng), 3.0, 0.2), Vec3(where(rng), 0, 1)));
  for (int i = 5; i < objects; i += 13)
    if (scene.contains("O" + std::to_string(i))) scene.remove("O" + std::to_string(i));
  scene.takeChanges();
}

std::set<std::string> meeting(const core::Scene& scene, const sdk::Aabb& region) {
  std::vector<const Entity*> found;
  scene.grid().near(region, found);
  std::set<std::string> ids;
  for (const Entity* e : found) {
    CHECK(ids.insert(e->id).second);  // each once
  }
  for (const auto& item : scene.grid().large())
    if (item.entity->world_box.intersects(region)) ids.insert(item.entity->id);
  return ids;
}

std::set<std::string> meetingByScan(const core::Scene& scene, const sdk::Aabb& region) {
  std::set<std::string> ids;
  for (const auto& [id, e] : scene.all())
    if (e.world_box.intersects(region)) ids.insert(id);
  return ids;
}

}  // namespace

TEST_CASE("the grid finds exactly the entities whose boxes meet a region, before and after changes", "[grid]") {
  std::mt19937 rng(5);
  core::Scene scene;
  populate(scene, rng, 400);
  std::uniform_real_distribution<double> where(-14.0, 14.0), extent(0.0, 4.0);
  for (int round = 0; round < 3; ++round) {
    for (int q = 0; q < 150; ++q) {
      const Vec3 lo(where(rng), where(rng), where(rng) / 7.0);
      const sdk::Aabb region{lo, lo + Vec3(extent(rng), extent(rng), extent(rng))};
      INFO("round " << round << ", region " << region.min.transpose() << " to " << region.max.transpose());
      CHECK(meeting(scene, region) == meetingByScan(scene, region));
    }
    // A region wider than the occupied cells takes the other path: the same answer.
    const sdk::Aabb everything{Vec3::Constant(-50), Vec3::Constant(50)};
    CHECK(meeting(scene, everything) == meetingByScan(scene, everything));
    disturb(scene, rng, 400);
  }
  // Every entity filed once: the small ones in cells, the large ones aside.
  std::size_t filed = scene.grid().large().size();
  for (const auto& cell : scene.grid().cells()) {
    filed += cell.items.size();
    for (const auto& item : cell.items) CHECK((item.box.center() - cell.centre).cwiseAbs().maxCoeff() <= 0.5 * core::SpatialGrid::kCell + 1e-9);
  }
  CHECK(filed == scene.all().size());
}

TEST_CASE("the entities placed behind a mover include every one occlusion culling accepts", "[grid]") {
  std::mt19937 rng(11);
  core::Scene scene;
  populate(scene, rng, 400);
  std::uniform_real_distribution<double> where(-12.0, 12.0), size(0.05, 1.5);
  std::size_t visited = 0, scanned = 0;
  for (int round = 0; round < 2; ++round) {
    for (const char* agent_id : {"ANN", "BOB"}) {
      const Entity& agent = scene.entity(agent_id);
      for (int m = 0; m < 40; ++m) {
        const Vec3 at(where(rng), where(rng), 1.2);
        const sdk::Aabb mover{at - Vec3::Constant(0.5 * size(rng)), at + Vec3::Constant(0.5 * size(rng))};
        std::set<std::string> behind, expected;
        core::forEachBehind(scene, agent, mover, [&](const Entity& e) { behind.insert(e.id); });
        for (const auto& [id, e] : scene.all())
          if (!sdk::isAgent(e.kind) && core::mayLieBetween(agent, e, mover)) expected.insert(id);
        INFO(agent_id << ", mover at " << at.transpose());
        for (const auto& id : expected) CHECK(behind.count(id) == 1);
        visited += behind.size();
        scanned += scene.all().size();
      }
    }
    disturb(scene, rng, 400);
  }
  // And it is a search, not a pass: a mover close to an eye hides much, most hide little.
  CHECK(visited < scanned / 3);
}

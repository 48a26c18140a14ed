#include "scheduling/occlusion_culling.hpp"

#include <algorithm>
#include <vector>

#include "queries/visibility/sampling.hpp"

namespace vantage::core {

bool mayLieBetween(const Entity& ea, const Entity& eb, const sdk::Aabb& box) {
  const Vec3 centre = box.center();
  const double radius = 0.5 * box.size().norm();
  auto near = [&](const Vec3& from, const sdk::Aabb& target) { return mayCross(from, target, box); };
  auto viewsOf = [](const Entity& e) {
    std::vector<Vec3> origins{e.body->eyes.pose.translation()};
    if (e.body->pointing) origins.push_back(e.body->pointing->pose.translation());
    return origins;
  };
  if (ea.body || eb.body) {
    for (const auto* pair : {&ea, &eb}) {
      const Entity& agent = *pair;
      const Entity& other = pair == &ea ? eb : ea;
      if (!agent.body) continue;
      for (const auto& origin : viewsOf(agent))
        if (near(origin, other.world_box)) return true;
    }
    return false;
  }
  const double reach = std::max(0.5 * ea.world_box.size().norm(), 0.5 * eb.world_box.size().norm());
  return segmentDistance(centre, ea.world_box.center(), eb.world_box.center()) <= reach + radius + 1e-6;
}

}  // namespace vantage::core

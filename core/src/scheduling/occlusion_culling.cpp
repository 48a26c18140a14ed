#include "scheduling/occlusion_culling.hpp"

#include <algorithm>

#include "queries/visibility/sampling.hpp"

namespace vantage::core {

bool mayLieBetween(const Entity& ea, const Entity& eb, const sdk::Aabb& box) {
  // Called for every candidate pair and mover of an update: nothing allocated, nothing
  // computed twice.
  if (ea.body || eb.body) {
    for (const Entity* agent : {&ea, &eb}) {
      if (!agent->body) continue;
      const sdk::Aabb& other = agent == &ea ? eb.world_box : ea.world_box;
      if (mayCross(agent->body->eyes.pose.translation(), other, box)) return true;
      if (agent->body->pointing && mayCross(agent->body->pointing->pose.translation(), other, box)) return true;
    }
    return false;
  }
  const double radius = 0.5 * box.size().norm();
  const double reach = std::max(0.5 * ea.world_box.size().norm(), 0.5 * eb.world_box.size().norm());
  return segmentDistance(box.center(), ea.world_box.center(), eb.world_box.center()) <= reach + radius + 1e-6;
}

}  // namespace vantage::core

#pragma once
// Occlusion culling: which motions can change what an agent sees. The scheduler re-evaluates
// a perspective pair for a mover only when the mover may lie on a line of sight between them.

#include <algorithm>

#include "world/scene.hpp"

namespace vantage::core {

// Whether something with world box @p box may hide part of one of @p a, @p b from the other
// (from an agent's eyes or pointing hand; between two objects, near the segment joining
// them). Conservative: false means it cannot.
bool mayLieBetween(const Entity& a, const Entity& b, const sdk::Aabb& box);

// Calls @p visit for every entity of @p scene other than an agent that may lie behind @p box
// as seen from @p agent's eyes or pointing hand: a superset of the objects o for which
// mayLieBetween(agent, o, box) holds, found through the scene's grid (the cells whose
// entities may be on such a line of sight), not by a pass over every entity.
template <class Visit>
void forEachBehind(const Scene& scene, const Entity& agent, const sdk::Aabb& box, Visit&& visit);

// Whether a ray from @p origin to any point of a ball of radius @p reach around @p centre may
// pass within @p radius of @p box_centre: segment distance, less the ball (the distance from a
// point to a segment moves no more than the segment's end does).
inline bool mayPass(const Vec3& box_centre, double radius, const Vec3& origin, const Vec3& centre, double reach) {
  const Vec3 ab = centre - origin;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((box_centre - origin).dot(ab) / len2, 0.0, 1.0) : 0.0;
  const double limit = reach + radius + 1e-6;
  return (box_centre - (origin + t * ab)).squaredNorm() <= limit * limit;
}

template <class Visit>
void forEachBehind(const Scene& scene, const Entity& agent, const sdk::Aabb& box, Visit&& visit) {
  if (!agent.body) return;
  Vec3 origins[2];
  int count = 0;
  origins[count++] = agent.body->eyes.pose.translation();
  if (agent.body->pointing) origins[count++] = agent.body->pointing->pose.translation();
  const Vec3 centre = box.center();
  const double radius = 0.5 * box.size().norm();
  // mayCross() accepts an entity whose segment from the origin passes within its radius plus
  // the box's: a cell whose ball of reach cannot, holds none; each entity of a cell that can is
  // tested the same way before it is visited.
  auto behind = [&](const Vec3& at, double reach) {
    for (int i = 0; i < count; ++i)
      if (mayPass(centre, radius, origins[i], at, reach)) return true;
    return false;
  };
  for (const SpatialGrid::Cell& cell : scene.grid().cells()) {
    if (!behind(cell.centre, cell.reach)) continue;
    for (const SpatialGrid::Item& item : cell.items)
      if (!item.agent && behind(item.box.center(), item.radius)) visit(*item.entity);
  }
  for (const SpatialGrid::Item& item : scene.grid().large())
    if (!item.agent) visit(*item.entity);
}

}  // namespace vantage::core

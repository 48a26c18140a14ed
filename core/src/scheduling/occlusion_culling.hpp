#pragma once
// Occlusion culling: which motions can change what an agent sees. The scheduler re-evaluates
// a perspective pair for a mover only when the mover may lie on a line of sight between them.

#include "world/scene.hpp"

namespace vantage::core {

// Whether something with world box @p box may hide part of one of @p a, @p b from the other
// (from an agent's eyes or pointing hand; between two objects, near the segment joining
// them). Conservative: false means it cannot.
bool mayLieBetween(const Entity& a, const Entity& b, const sdk::Aabb& box);

}  // namespace vantage::core

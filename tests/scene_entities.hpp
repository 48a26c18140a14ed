#pragma once
// Entities for tests that build a core::Scene directly: a box at a place, a person standing.

#include <string>

#include "world/scene.hpp"

namespace vantage::testing {

inline core::Entity boxEntity(const std::string& id, const Vec3& size, const Vec3& at) {
  core::Entity e;
  e.id = id;
  e.shape = sdk::BoxShape{size};
  e.pose = Pose::Identity();
  e.pose.translation() = at;
  return e;
}

inline core::Entity humanEntity(const std::string& id, const Vec3& at) {
  core::Entity e;
  e.id = id;
  e.kind = EntityKind::Human;
  e.pose = Pose::Identity();
  e.pose.translation() = at;
  return e;
}

}  // namespace vantage::testing

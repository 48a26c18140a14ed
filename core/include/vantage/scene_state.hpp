#pragma once
/// @file scene_state.hpp
/// @brief The scene as the engine holds it, for hosts that draw or stream it: every entity's
/// pose and shape, agents' body parts in the world and their viewpoints.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vantage/entities.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage {

/// One shaped part of an agent's body, placed in the world (a human's forearm, a robot link's
/// visual geometry).
struct BodyPartState {
  std::string name;
  std::shared_ptr<const Shape> shape;
  Pose pose = Pose::Identity();  ///< of the shape, in the world
};

/// An entity of the scene. Pointers stay valid until the scene next changes.
struct EntityState {
  EntityId id;
  EntityKind kind = EntityKind::Object;
  Pose pose = Pose::Identity();
  const Shape* shape = nullptr;  ///< an object's geometry in its own frame (agents: NoShape)
  bool movable = true;
  std::optional<Vec3> color;     ///< an object's display colour (ObjectSpec::color), when given
  sdk::Aabb box;                 ///< world-aligned, of the whole entity
  std::uint64_t revision = 0;    ///< changes whenever anything about the entity changes
  std::uint64_t shape_revision = 0;  ///< changes when its geometry is replaced
  // Agents:
  sdk::AgentState agent;
  std::vector<BodyPartState> parts;  ///< the visual geometry of its body
  std::optional<sdk::Viewpoint> eyes, attention, pointing;
};

}  // namespace vantage

#pragma once
/// @file perception.hpp
/// @brief One perception report applied as a whole: entities removed, added and moved,
/// agents' gaze, pointing and joints. Engine::apply() checks all of it before changing
/// anything.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vantage/entities.hpp"

namespace vantage {

/// A change to an agent. `*_set` says the value was reported; a reported empty value resets
/// it (no gaze target: looking straight ahead; no pointing: not pointing).
struct AgentUpdate {
  EntityId id;
  bool gaze_set = false;
  std::optional<Vec3> gaze;
  std::string gaze_entity;  ///< when set, the entity looked at (followed as it moves)
  bool pointing_set = false;
  std::optional<sdk::Pointing> pointing;
  std::map<std::string, double> joints;  ///< degrees (revolute), metres (prismatic)
  std::optional<sdk::Posture> posture;   ///< humans: a new posture (the agent stays, with its facts)
};

/// A perception report, applied in this order: remove, add, move, agents. Each item may
/// carry the name of the field it came from, which errors then name (a live host sets it
/// to the JSON path; the default is `remove[2]`, `add[0]`, `move[1]`, `agents[0]`).
struct PerceptionUpdate {
  template <class T>
  struct Item {
    T value;
    std::string field;
  };
  std::vector<Item<EntityId>> remove;
  std::vector<Item<ObjectSpec>> add_objects;
  std::vector<Item<AgentSpec>> add_agents;
  std::vector<Item<std::pair<EntityId, Pose>>> moves;
  std::vector<Item<AgentUpdate>> agents;

  bool empty() const {
    return remove.empty() && add_objects.empty() && add_agents.empty() && moves.empty() && agents.empty();
  }
};

}  // namespace vantage

#pragma once
// The scene in Foxglove's schemas: foxglove.SceneUpdate (objects, body parts, fields of view
// and attention, gaze and pointing) and foxglove.FrameTransforms (one frame per object, body
// part and viewpoint). Geometry is sent once per shape, in its own frame; motion is /tf only.

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "protocol.hpp"
#include "vantage/scene_state.hpp"

namespace vantage::serve {

/// Builds SceneUpdate and FrameTransforms messages. The broadcast methods remember what they
/// last sent, so that each message carries only what changed; the full ones are for a new
/// subscriber and leave that memory alone.
class FoxgloveScene {
 public:
  /// Every entity (after deleting all): what a new /scene subscriber gets first.
  Json fullScene(const std::vector<EntityState>& scene, double time) const;
  /// Entities that are new or whose geometry changed, and deletions of those that went;
  /// nullopt when nothing did.
  std::optional<Json> sceneChanges(const std::vector<EntityState>& scene, double time);
  /// Every frame: what a new /tf subscriber gets first.
  Json allTransforms(const std::vector<EntityState>& scene, double time) const;
  /// Frames of the entities that changed since the last call; nullopt when none did.
  std::optional<Json> transformChanges(const std::vector<EntityState>& scene, double time);

  /// The frame of an entity's body part or viewpoint: `AGENT/part`, `AGENT/eyes`...
  static std::string partFrame(const EntityId& agent, const std::string& part) { return agent + "/" + part; }

 private:
  struct Sent {
    std::vector<std::string> entities;  // SceneEntity ids it produced
    std::string signature;              // what its geometry depended on
  };
  std::map<EntityId, Sent> sent_;
  std::map<EntityId, std::uint64_t> transform_revisions_;
};

}  // namespace vantage::serve

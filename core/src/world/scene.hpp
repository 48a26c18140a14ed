#pragma once
// The synchronized scene: what perception last reported, and what changed since the last step.

#include <deque>
#include <map>
#include <optional>
#include <memory>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "world/bodies.hpp"
#include "world/spatial_grid.hpp"
#include "vantage/entities.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage::core {

struct Entity {
  EntityId id;
  EntityKind kind = EntityKind::Object;
  Pose pose = Pose::Identity();
  Shape shape;
  bool movable = true;
  std::optional<Vec3> color;  // for display only
  sdk::AgentState agent;
  std::optional<AgentSpec> agent_spec;  // robots' URDF, camera, joints...
  std::shared_ptr<const RobotModel> robot;  // robots with a URDF
  std::shared_ptr<const AgentBody> body;    // agents: parts and viewpoints, at the current state
  sdk::Aabb local_box;                  // of the shape, in the entity frame
  sdk::Aabb world_box;
  std::uint64_t shape_revision = 0;     // bumps on shape changes, for geometry caches
  std::uint64_t revision = 0;           // bumps on any change, for the ray scene
};

// What changed since the scheduler last looked.
struct ChangeSet {
  std::map<EntityId, sdk::AspectMask> changed;
  std::set<EntityId> added;
  std::set<EntityId> removed;
  // World boxes of changed and removed entities before their first change: with the
  // current boxes, where they may have stopped or started hiding something.
  std::map<EntityId, sdk::Aabb> previous_boxes;
  bool empty() const { return changed.empty() && added.empty() && removed.empty(); }
};

// Receives every (entity, aspect) a relation reads, to audit declared dependencies.
class ReadRecorder {
 public:
  virtual ~ReadRecorder() = default;
  virtual void read(const EntityId& id, sdk::Aspect aspect) = 0;
};

class Scene final : public sdk::SceneView {
 public:
  Scene() = default;
  // The grid holds the addresses of the entities: a scene is not copied.
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // Adds or replaces an entity; a mesh shape must already hold its triangles.
  void add(Entity entity);
  void remove(const EntityId& id);
  void setPose(const EntityId& id, const Pose& pose);
  // With @p entity, the gaze follows that entity's centre.
  void setGaze(const EntityId& id, std::optional<Vec3> target, const EntityId& entity = "");
  void setPointing(const EntityId& id, std::optional<sdk::Pointing> pointing);
  // A robot's joint values (as written: degrees or metres), merged into its current ones.
  void setJoints(const EntityId& id, const std::map<std::string, double>& joints);
  // A human's posture: its body changes shape where it stands.
  void setPosture(const EntityId& id, sdk::Posture posture);

  const Entity& entity(const EntityId& id) const;
  // The entity, or nullptr when there is none: one lookup where contains() then entity() are two.
  const Entity* find(const EntityId& id) const {
    auto it = index_.find(id);
    return it == index_.end() ? nullptr : it->second;
  }
  const std::map<EntityId, Entity>& all() const { return entities_; }
  // Bumps on every change of any entity, its removal included.
  std::uint64_t revision() const { return next_revision_; }
  // The entities changed (added, changed or removed) after revision @p since, each once; nullopt
  // when the change log no longer reaches back so far. Lets a cache follow a large scene by
  // what changed instead of a pass over every entity.
  std::optional<std::vector<EntityId>> changedSince(std::uint64_t since) const;
  std::vector<EntityId> ids(bool agents) const;
  // The agents' ids, without a pass over the scene.
  const std::set<EntityId>& agentIds() const { return agent_ids_; }
  // How many agents (or objects) the scene holds, without a pass over them.
  std::size_t count(bool agents) const {
    return agents ? agent_ids_.size() : entities_.size() - agent_ids_.size();
  }
  // The entities by where they are: lets a small update find what is near it, or on a line of
  // sight it crosses, without a pass over every entity.
  const SpatialGrid& grid() const { return grid_; }

  // Hands the accumulated changes over and starts a new change set.
  ChangeSet takeChanges();
  const ChangeSet& pendingChanges() const { return pending_; }

  void setRecorder(ReadRecorder* recorder) const { recorder_ = recorder; }

  // sdk::SceneView
  std::vector<EntityId> entities() const override;
  bool contains(const EntityId& id) const override;
  EntityKind kind(const EntityId& id) const override;
  bool movable(const EntityId& id) const override;
  Pose pose(const EntityId& id) const override;
  const Shape& shape(const EntityId& id) const override;
  sdk::Aabb box(const EntityId& id) const override;
  sdk::AgentState agent(const EntityId& id) const override;

 private:
  Entity& mutableEntity(const EntityId& id);
  void mark(const EntityId& id, sdk::AspectMask aspects);
  void rebuild(Entity& e);  // world box, and an agent's body
  void refresh(Entity& e) {  // an entity of the scene: rebuilt and filed anew
    rebuild(e);
    grid_.place(e);
  }
  // Agents whose gaze or pointing follows entity @p id: their targets and bodies anew.
  void refreshFollowersOf(const EntityId& id);
  std::set<EntityId> followers_;  // agents with a gaze or pointing target named by entity
  void record(const EntityId& id, sdk::Aspect aspect) const {
    if (recorder_) recorder_->read(id, aspect);
  }

  void logChange(const EntityId& id);

  std::map<EntityId, Entity> entities_;
  // The same entities by hash, for lookups: per pair and per ray, an ordered map's string
  // comparisons cost more than the work they find (the map keeps the order iterations use).
  std::unordered_map<EntityId, Entity*> index_;
  std::set<EntityId> agent_ids_;  // of entities_
  SpatialGrid grid_;              // of entities_
  ChangeSet pending_;
  // (revision, entity) of the latest changes, oldest first; kChangeLog of them.
  static constexpr std::size_t kChangeLog = 1 << 16;
  std::deque<std::pair<std::uint64_t, EntityId>> change_log_;
  std::uint64_t next_shape_revision_ = 1;
  std::uint64_t next_revision_ = 1;
  mutable ReadRecorder* recorder_ = nullptr;
};

// The box of a shape in its own frame.
sdk::Aabb localBox(const Shape& shape);
// The world-aligned box of a shape placed at a pose (exact for meshes and boxes).
sdk::Aabb worldBox(const Shape& shape, const sdk::Aabb& local, const Pose& pose);

}  // namespace vantage::core

#pragma once
// What each agent believes of the scene (deployment `beliefs: per_agent`): for every object
// it perceived, the pose and shape it perceived last. Updated once per step, serially, from
// the measurements of a perception relation (sees), from what the agent is told (inform), and
// from seeing the place where it believes an object is, empty. Agents are not tracked: every
// agent knows where every agent is; nor is furniture (`movable: false`) unless the settings
// say it is perceived like other objects. Robots (and agents declared as perceivers) believe the
// scene itself: it is their perception.

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "queries/geometry.hpp"
#include "world/scene.hpp"
#include "vantage/deployment.hpp"

namespace vantage::core {

// One agent's belief of one object.
struct Belief {
  Pose pose = Pose::Identity();
  std::uint64_t shape_revision = 0;  // of the scene's shape it perceived
  // The shape it perceived, once the scene's has changed since (nullptr while they are the same).
  std::shared_ptr<const Shape> kept_shape;
  sdk::Aabb world_box;
  // False once the agent saw the place empty: it knows of the object, not where it is.
  bool located = true;
  // Whether the belief equals the scene (same pose, same shape): evaluations are then shared.
  bool agrees = true;
  double perceived_at = 0.0;  // when it perceived the object there, or was told
  double last_seen = 0.0;     // the last update it perceived the object (or was told)
  int misses = 0;             // consecutive updates it saw the believed place empty
};

// What changed for one agent in one update, for the relations that read beliefs.
struct AgentBeliefChanges {
  bool everything = false;        // the agent (re)appeared: all its pairs anew
  std::set<EntityId> objects;     // objects whose belief, or its agreement with the scene, changed
};
using BeliefChanges = std::map<EntityId, AgentBeliefChanges>;

// One measurement of the perception relation: how much of @c object @c agent sees.
struct Perception {
  EntityId object;
  EntityId agent;
  double ratio = 0.0;
};

// How far an update decided what each agent sees (Beliefs::update): under a frame budget
// the perception relation may owe some of its (object, agent) pairs, as Perception orders them.
struct Sightings {
  // Pairs whose sighting is not evaluated yet: an empty believed place does not count
  // against them until it is.
  const std::set<std::pair<EntityId, EntityId>>* undecided = nullptr;
  // A catch-up (no new perception): empty believed places count only for these pairs, those
  // whose sighting of the last perception update it decided, so that each counts once per
  // perception update, as without a budget.
  const std::set<std::pair<EntityId, EntityId>>* decided_now = nullptr;
};

class Beliefs {
 public:
  Beliefs(const Scene& scene, const Geometry& geometry, BeliefSettings settings);

  const BeliefSettings& settings() const { return settings_; }
  // What @p agent believes of each object it has perceived, by id; null when nothing.
  const std::map<EntityId, Belief>* heldBy(const EntityId& agent) const {
    auto it = beliefs_.find(agent);
    return it == beliefs_.end() ? nullptr : &it->second;
  }
  // True for an agent whose belief is the scene itself (robots, declared perceivers).
  bool perceivesScene(const EntityId& agent) const;
  // The agent's belief of @p object, or nullptr when it never perceived it (or it left).
  const Belief* of(const EntityId& agent, const EntityId& object) const;
  // Whether @p agent's view of entity @p id is the scene's: an agent, a perceiver, or an
  // object believed where it is.
  bool agrees(const EntityId& agent, const EntityId& id) const;
  // Whether @p agent knows where entity @p id is (agents: always, when in the scene).
  bool locates(const EntityId& agent, const EntityId& id) const;
  // Whether every object of the scene is believed where it is by @p agent.
  bool agreesOnAll(const EntityId& agent) const;
  // The objects @p agent locates elsewhere than the scene has them (located, not agreeing), as
  // of the last update: with the scene's grid, what a search near a place needs besides it.
  using Held = std::pair<const EntityId, Belief>;
  const std::vector<const Held*>& differing(const EntityId& agent) const;
  // The agents that hold beliefs, present or gone (a gone agent's beliefs wait for its return).
  std::vector<EntityId> holders() const;

  // Puts back a belief a journal recorded (after a restart): @p belief's pose, shape
  // (kept_shape, or the scene's when null), located and times; the rest follows from the scene.
  void restore(const EntityId& agent, const EntityId& object, Belief belief);

  // The beliefs whose count of empty sightings changed since the last call, which no
  // BeliefChanges lists (nothing to evaluate anew), but a journal records.
  std::set<std::pair<EntityId, EntityId>> takeRecounted() { return std::exchange(recounted_, {}); }

  // The agent is told where @p object is now: applied at the next update.
  void inform(const EntityId& agent, const EntityId& object);
  // Before the scene replaces @p id's shape: beliefs of the current one keep a copy.
  void keepShapeOf(const EntityId& id);

  // One update, after the scene relations ran: entities gone, agents appeared, informs,
  // perceptions (over the threshold), the scene's changes that make beliefs agree or differ,
  // and believed places seen empty. Returns what changed, per agent.
  BeliefChanges update(const ChangeSet& changes, const std::vector<Perception>& perceptions, double time,
                       Sightings sightings = Sightings{});

  // Whether @p agent sees the place of @p belief, in its field of attention (or of view) and
  // unoccluded, for more than the threshold's share of it (sample points over the believed box).
  bool placeInView(const EntityId& agent, const Belief& belief) const;

 private:
  void perceive(const EntityId& agent, const Entity& object, double time, BeliefChanges& out);
  bool equalsScene(const Belief& b, const Entity& e) const;
  // Agents, and furniture when it is known: in every belief as the scene has them.
  bool knownToAll(const EntityId& id) const;
  bool knownToAll(const Entity& entity) const;

  const Scene& scene_;
  const Geometry& geometry_;
  BeliefSettings settings_;
  std::map<EntityId, std::map<EntityId, Belief>> beliefs_;  // agent -> object -> belief
  std::set<EntityId> present_;                              // agents in the scene at the last update
  std::map<EntityId, std::vector<const Held*>> differing_;  // per present agent, after update()
  std::vector<std::pair<EntityId, EntityId>> informed_;     // pending (agent, object)
  std::set<std::pair<EntityId, EntityId>> recounted_;      // misses changed, until takeRecounted()
};

// The scene as one agent believes it: objects it located, at the poses and with the shapes it
// believes; every agent as it is. What relations that read beliefs evaluate against.
class BeliefView final : public sdk::SceneView {
 public:
  BeliefView(const Scene& scene, const Beliefs& beliefs, EntityId agent)
      : scene_(scene), beliefs_(beliefs), agent_(std::move(agent)) {}
  const EntityId& agent() const { return agent_; }

  std::vector<EntityId> entities() const override;
  bool contains(const EntityId& id) const override;
  EntityKind kind(const EntityId& id) const override;
  bool movable(const EntityId& id) const override;
  Pose pose(const EntityId& id) const override;
  const Shape& shape(const EntityId& id) const override;
  sdk::Aabb box(const EntityId& id) const override;
  sdk::AgentState agent(const EntityId& id) const override;

  // An entity the agent locates, with the box it believes.
  struct Located {
    const EntityId* id;
    sdk::Aabb box;
    EntityKind kind;
  };
  // Every entity the agent locates, sorted by id: one pass over the scene and the agent's
  // beliefs together (both sorted by id), without a lookup per entity.
  std::vector<Located> located() const;

 private:
  // The belief to use for @p id, nullptr when the scene's state is the believed one.
  const Belief* differing(const EntityId& id) const;
  void check(const EntityId& id) const;

  const Scene& scene_;
  const Beliefs& beliefs_;
  EntityId agent_;
};

// Geometry over a belief view: distances between believed geometries. What an agent can do
// now (visibility, pointing, reach) is computed on the scene: a relation reading beliefs
// that asks for it gets an error naming the query.
class BeliefGeometry final : public sdk::GeometryQueries {
 public:
  BeliefGeometry(const Geometry& geometry, const Scene& scene, const Beliefs& beliefs, const BeliefView& view)
      : geometry_(geometry), scene_(scene), beliefs_(beliefs), view_(view) {}
  double distance(const EntityId& a, const EntityId& b) const override;
  std::optional<sdk::Viewpoint> viewpoint(const EntityId& agent, sdk::ViewKind kind) const override;
  sdk::Visibility visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                             double threshold) const override;
  std::optional<EntityId> alongAxis(const EntityId& viewer, const sdk::Viewpoint& from) const override;
  using sdk::GeometryQueries::reach;
  sdk::Reach reach(const EntityId& agent, const EntityId& target, const sdk::ReachOptions& options) const override;

 private:
  const Geometry& geometry_;
  const Scene& scene_;
  const Beliefs& beliefs_;
  const BeliefView& view_;
};

}  // namespace vantage::core

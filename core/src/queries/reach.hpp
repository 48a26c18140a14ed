#pragma once
// The reach search (paper formula 4): the chains an agent reaches with, collision checks of a
// chain's posture against the scene, and the search for a collision-free posture with the end
// effector at the target, as a bounded number of collision-aware IK runs.
//
// Thread safety: queries read the scene and the collision shapes (brought up to date before
// a step), build a chain once per body model under a lock, and keep each answer's posture
// (the next query's first seed for the same agent, target and end effector) under another.

#include <atomic>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <tuple>

#include "queries/collision.hpp"
#include "world/kinematics.hpp"
#include "world/scene.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage::core {

class ReachSearch {
 public:
  ReachSearch(const Scene& scene, const CollisionShapes& shapes) : scene_(scene), shapes_(shapes) {}

  // How a person's own body is modelled: by anatomy (the default: self-contacts allowed per
  // part pair, the legs checked, the arm kept off the body, reaching postures among the
  // seeds, the flesh resting on furniture), or, for comparison in the bench, as a robot's
  // is: the links that touch in the comfortable posture never collide, no other contact is
  // allowed. Set before the first query.
  enum class PersonModel { Anatomy, RestContacts };
  void setPersonModel(PersonModel model) { person_model_ = model; }

  // The search for a collision-free posture.
  sdk::Reach reach(const EntityId& agent, const EntityId& target, const sdk::ReachOptions& options) const;
  // The chains an agent reaches with (cached per body model).
  const std::vector<KinematicChain>& chainsOf(const Entity& agent) const;
  // Furniture a chain's links overlap or touch at its starting posture: (entity, link) -> depth (0: touching).
  using StartOverlaps = std::map<std::pair<EntityId, std::string>, double>;
  StartOverlaps startOverlaps(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q) const;
  // What the chain at posture @p q collides with: entities of the environment (all but
  // @p agent and @p target) and @p agent itself for self-collisions. A link's contact with
  // furniture it overlapped at the start (@p tolerated) counts only where it goes deeper.
  std::vector<EntityId> collisions(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                                   const EntityId& target, const StartOverlaps* tolerated = nullptr) const;
  // How deep the chain at posture @p q goes into @p blockers (the deepest contact, metres;
  // @p agent among them for self-collisions).
  double penetration(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                     const std::vector<EntityId>& blockers) const;
  // Pairs of a chain's links (two or more joints apart) that collide at posture @p q: a
  // robot's contacts as drawn.
  std::set<std::pair<std::string, std::string>> selfContacts(const KinematicChain& chain, const Eigen::VectorXd& q) const;
  // IK solves run since construction, and the time spent in them.
  std::uint64_t ikSolves() const { return ik_solves_.load(); }
  double ikSeconds() const { return 1e-9 * static_cast<double>(ik_nanoseconds_.load()); }
  // Drops the warm starts of agents or targets gone from the scene. Between steps.
  void forgetWarmStartsOfGone();

  struct PlacedLink;  // one link's geometry at a posture

 private:
  class ObstacleField;
  // The deepest contact of the chain's links (placed at a posture) with the agent's own body,
  // its other links and its still parts, beyond what the chain allows; none when there is
  // none. With @p first, stops at the first such contact.
  std::optional<double> selfCollision(const Entity& agent, const KinematicChain& chain,
                                      const std::vector<PlacedLink>& links, bool first) const;
  // The chain's link geometry at posture @p q.
  std::vector<PlacedLink> placedLinks(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q) const;
  // Calls f(geometry, pose, world box) for each collision shape of @p e (an agent's body
  // parts, or the object's shape) until f returns true.
  template <class F>
  void forEachCollisionShape(const Entity& e, F&& f) const;

  const Scene& scene_;
  const CollisionShapes& shapes_;
  PersonModel person_model_ = PersonModel::Anatomy;
  mutable std::mutex chains_mutex_;
  mutable std::map<std::string, std::vector<KinematicChain>> chains_;  // by body model key; never erased
  mutable std::mutex warm_mutex_;
  mutable std::map<std::tuple<EntityId, EntityId, std::string>, Eigen::VectorXd> warm_starts_;
  mutable std::atomic<std::uint64_t> ik_solves_{0};
  mutable std::atomic<std::uint64_t> ik_nanoseconds_{0};
};

}  // namespace vantage::core

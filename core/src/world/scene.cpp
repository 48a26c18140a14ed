#include "world/scene.hpp"

#include <limits>
#include <stdexcept>
#include <utility>

#include "world/overloaded.hpp"

namespace vantage::core {

sdk::Aabb localBox(const Shape& shape) {
  return std::visit(
      Overloaded{
          [](const sdk::NoShape&) { return sdk::Aabb{}; },
          [](const sdk::BoxShape& b) { return sdk::Aabb{-0.5 * b.size, 0.5 * b.size}; },
          [](const sdk::CylinderShape& c) {
            const Vec3 half(c.radius, c.radius, 0.5 * c.height);
            return sdk::Aabb{-half, half};
          },
          [](const sdk::SphereShape& s) {
            return sdk::Aabb{Vec3::Constant(-s.radius), Vec3::Constant(s.radius)};
          },
          [](const sdk::MeshShape& m) {
            sdk::Aabb box{Vec3::Constant(std::numeric_limits<double>::infinity()),
                          Vec3::Constant(-std::numeric_limits<double>::infinity())};
            for (const auto& v : m.vertices) {
              box.min = box.min.cwiseMin(v);
              box.max = box.max.cwiseMax(v);
            }
            if (m.vertices.empty()) box = {};
            return box;
          },
      },
      shape);
}

sdk::Aabb worldBox(const Shape& shape, const sdk::Aabb& local, const Pose& pose) {
  if (const auto* mesh = std::get_if<sdk::MeshShape>(&shape); mesh && !mesh->vertices.empty()) {
    sdk::Aabb box{Vec3::Constant(std::numeric_limits<double>::infinity()),
                  Vec3::Constant(-std::numeric_limits<double>::infinity())};
    for (const auto& v : mesh->vertices) {
      const Vec3 w = pose * v;
      box.min = box.min.cwiseMin(w);
      box.max = box.max.cwiseMax(w);
    }
    return box;
  }
  if (const auto* cyl = std::get_if<sdk::CylinderShape>(&shape)) {
    // Exact box of a cylinder: the two end discs, each contributing r*sqrt(1 - a_i^2).
    const Vec3 axis = pose.linear().col(2);
    const Vec3 centre = pose.translation();
    const Vec3 disc = cyl->radius * (Vec3::Ones() - axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
    const Vec3 half_axis = (0.5 * cyl->height * axis).cwiseAbs();
    return {centre - half_axis - disc, centre + half_axis + disc};
  }
  if (std::holds_alternative<sdk::SphereShape>(shape)) {
    return {pose.translation() + local.min, pose.translation() + local.max};
  }
  // Boxes (and no shape): the rotated corners.
  const Vec3 centre = pose * local.center();
  const Vec3 half = pose.linear().cwiseAbs() * (0.5 * local.size());
  return {centre - half, centre + half};
}

void Scene::logChange(const EntityId& id) {
  change_log_.emplace_back(next_revision_, id);
  if (change_log_.size() > kChangeLog) change_log_.pop_front();
}

std::optional<std::vector<EntityId>> Scene::changedSince(std::uint64_t since) const {
  std::vector<EntityId> out;
  if (since >= next_revision_) return out;
  // Revisions since+1 .. now must all be in the log (its oldest entry at or before since+1).
  if (change_log_.empty() || change_log_.front().first > since + 1) return std::nullopt;
  std::set<EntityId> seen;
  for (auto it = change_log_.rbegin(); it != change_log_.rend() && it->first > since; ++it)
    if (seen.insert(it->second).second) out.push_back(it->second);
  return out;
}

void Scene::rebuild(Entity& e) {
  e.revision = ++next_revision_;
  logChange(e.id);
  if (sdk::isAgent(e.kind)) {
    // Targets named by entity follow its centre (while it is perceived; after, its last one).
    auto centreOf = [&](const std::string& id) -> std::optional<Vec3> {
      auto it = entities_.find(id);
      if (id.empty() || id == e.id || it == entities_.end()) return std::nullopt;
      return it->second.world_box.center();
    };
    if (auto c = centreOf(e.agent.gaze_entity)) e.agent.gaze_target = *c;
    if (e.agent.pointing)
      if (auto c = centreOf(e.agent.pointing->target_entity)) e.agent.pointing->target = *c;
    if (!e.agent.gaze_entity.empty() || (e.agent.pointing && !e.agent.pointing->target_entity.empty()))
      followers_.insert(e.id);
    else
      followers_.erase(e.id);
    if (e.kind == EntityKind::Human) {
      e.body = std::make_shared<const AgentBody>(humanBody(e.pose, e.agent));
    } else {
      static const AgentSpec kBareRobot{};
      e.body = std::make_shared<const AgentBody>(
          robotBody(e.pose, e.agent_spec ? *e.agent_spec : kBareRobot, e.robot.get(), e.agent));
    }
    e.world_box = e.body->box;
  } else {
    e.world_box = worldBox(e.shape, e.local_box, e.pose);
  }
}

void Scene::add(Entity entity) {
  entity.local_box = localBox(entity.shape);
  rebuild(entity);
  entity.shape_revision = next_shape_revision_++;
  const EntityId id = entity.id;
  const auto previous = entities_.find(id);
  const bool existed = previous != entities_.end();
  if (existed && sdk::isAgent(previous->second.kind)) agent_ids_.erase(id);
  if (sdk::isAgent(entity.kind)) agent_ids_.insert(id);
  Entity& stored = entities_[id];
  stored = std::move(entity);
  index_[id] = &stored;
  grid_.place(stored);
  if (existed) {
    mark(id, sdk::Aspect::Pose | sdk::Aspect::Shape);
    pending_.changed[id] |= static_cast<sdk::AspectMask>(sdk::Aspect::Gaze) |
                            static_cast<sdk::AspectMask>(sdk::Aspect::Pointing);
  } else {
    // Removed then added again in one step: the scheduler drops the old pairs, then
    // evaluates the new entity whole.
    pending_.changed.erase(id);
    pending_.added.insert(id);
  }
  refreshFollowersOf(id);
}

void Scene::remove(const EntityId& id) {
  auto it = entities_.find(id);
  if (it == entities_.end()) throw std::out_of_range("no entity '" + id + "' to remove");
  pending_.previous_boxes.emplace(id, it->second.world_box);
  if (sdk::isAgent(it->second.kind)) agent_ids_.erase(id);
  grid_.remove(it->second);
  index_.erase(id);
  entities_.erase(it);
  followers_.erase(id);
  ++next_revision_;
  logChange(id);
  pending_.changed.erase(id);
  if (pending_.added.erase(id) == 0) pending_.removed.insert(id);
}

void Scene::setPose(const EntityId& id, const Pose& pose) {
  Entity& e = mutableEntity(id);
  mark(id, static_cast<sdk::AspectMask>(sdk::Aspect::Pose));
  e.pose = pose;
  refresh(e);
  refreshFollowersOf(id);
}

void Scene::refreshFollowersOf(const EntityId& id) {
  for (const auto& follower : std::vector<EntityId>(followers_.begin(), followers_.end())) {
    auto it = entities_.find(follower);
    if (it == entities_.end() || follower == id) continue;
    Entity& a = it->second;
    sdk::AspectMask aspects = 0;
    if (a.agent.gaze_entity == id) aspects |= static_cast<sdk::AspectMask>(sdk::Aspect::Gaze);
    if (a.agent.pointing && a.agent.pointing->target_entity == id)
      aspects |= static_cast<sdk::AspectMask>(sdk::Aspect::Pointing);
    if (!aspects) continue;
    mark(follower, aspects);
    refresh(a);
  }
}

void Scene::setGaze(const EntityId& id, std::optional<Vec3> target, const EntityId& entity) {
  Entity& e = mutableEntity(id);
  if (!sdk::isAgent(e.kind)) throw std::invalid_argument("'" + id + "' is not an agent: it has no gaze");
  mark(id, static_cast<sdk::AspectMask>(sdk::Aspect::Gaze));
  e.agent.gaze_target = target;
  e.agent.gaze_entity = entity;
  refresh(e);
}

void Scene::setPointing(const EntityId& id, std::optional<sdk::Pointing> pointing) {
  Entity& e = mutableEntity(id);
  if (!sdk::isAgent(e.kind)) throw std::invalid_argument("'" + id + "' is not an agent: it cannot point");
  mark(id, static_cast<sdk::AspectMask>(sdk::Aspect::Pointing));
  e.agent.pointing = std::move(pointing);
  refresh(e);
}

void Scene::setJoints(const EntityId& id, const std::map<std::string, double>& joints) {
  Entity& e = mutableEntity(id);
  if (e.kind != EntityKind::Robot || !e.agent_spec) throw std::invalid_argument("'" + id + "' is not a robot");
  mark(id, static_cast<sdk::AspectMask>(sdk::Aspect::Shape));  // its body changes shape
  for (const auto& [name, value] : joints) e.agent_spec->joints[name] = value;
  refresh(e);
}

void Scene::setPosture(const EntityId& id, sdk::Posture posture) {
  Entity& e = mutableEntity(id);
  if (e.kind != EntityKind::Human) throw std::invalid_argument("'" + id + "' is not a human");
  if (e.agent.posture == posture) return;
  // Eyes and hands move with the body: its shape, and what its views and pointing read.
  mark(id, sdk::Aspect::Shape | sdk::Aspect::Pose);
  pending_.changed[id] |= static_cast<sdk::AspectMask>(sdk::Aspect::Gaze) | static_cast<sdk::AspectMask>(sdk::Aspect::Pointing);
  e.agent.posture = posture;
  refresh(e);
}

void Scene::mark(const EntityId& id, sdk::AspectMask aspects) {
  if (pending_.added.count(id)) return;  // new entities are evaluated whole anyway
  pending_.changed[id] |= aspects;
  pending_.previous_boxes.emplace(id, entity(id).world_box);  // keeps the first
}

ChangeSet Scene::takeChanges() { return std::exchange(pending_, ChangeSet{}); }

const Entity& Scene::entity(const EntityId& id) const {
  auto it = index_.find(id);
  if (it == index_.end()) throw std::out_of_range("no entity '" + id + "' in the scene");
  return *it->second;
}

Entity& Scene::mutableEntity(const EntityId& id) {
  return const_cast<Entity&>(static_cast<const Scene*>(this)->entity(id));
}

std::vector<EntityId> Scene::ids(bool agents) const {
  if (agents) return {agent_ids_.begin(), agent_ids_.end()};
  std::vector<EntityId> out;
  out.reserve(entities_.size() - agent_ids_.size());
  for (const auto& [id, e] : entities_)
    if (sdk::isAgent(e.kind) == agents) out.push_back(id);
  return out;
}

std::vector<EntityId> Scene::entities() const {
  std::vector<EntityId> out;
  out.reserve(entities_.size());
  for (const auto& kv : entities_) out.push_back(kv.first);
  return out;
}
bool Scene::contains(const EntityId& id) const { return index_.count(id) != 0; }
EntityKind Scene::kind(const EntityId& id) const { return entity(id).kind; }
bool Scene::movable(const EntityId& id) const { return entity(id).movable; }
Pose Scene::pose(const EntityId& id) const {
  const Entity& e = entity(id);
  record(id, sdk::Aspect::Pose);
  return e.pose;
}
const Shape& Scene::shape(const EntityId& id) const {
  const Entity& e = entity(id);
  record(id, sdk::Aspect::Shape);
  return e.shape;
}
sdk::Aabb Scene::box(const EntityId& id) const {
  const Entity& e = entity(id);
  record(id, sdk::Aspect::Pose);
  record(id, sdk::Aspect::Shape);
  return e.world_box;
}
sdk::AgentState Scene::agent(const EntityId& id) const {
  const Entity& e = entity(id);
  if (!sdk::isAgent(e.kind)) throw std::out_of_range("'" + id + "' is not an agent");
  record(id, sdk::Aspect::Gaze);
  record(id, sdk::Aspect::Pointing);
  return e.agent;
}

}  // namespace vantage::core

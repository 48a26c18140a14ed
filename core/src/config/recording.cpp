#include "config/recording.hpp"

#include <algorithm>
#include <filesystem>
#include <map>

#include "world/overloaded.hpp"

namespace vantage::core {
namespace {

using Json = nlohmann::ordered_json;

Json vec(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json targetRecord(const std::optional<Vec3>& point, const std::string& entity) {
  if (!entity.empty()) return Json{{"target", entity}};
  if (point) return Json{{"target", vec(*point)}};
  return nullptr;
}

Json pointingRecord(const std::optional<sdk::Pointing>& p) {
  if (!p) return nullptr;
  Json j = Json::object();
  if (!p->hand.empty()) j["hand"] = p->hand;
  if (!p->target_entity.empty()) j["target"] = p->target_entity;
  else j["target"] = vec(p->target);
  return j;
}

Json agentRecord(const AgentSpec& a) {
  Json j{{"id", a.id}, {"kind", a.kind == EntityKind::Robot ? "robot" : "human"}, {"pose", poseRecord(a.pose)}};
  if (a.kind == EntityKind::Human) {
    j["height"] = a.state.height;
    j["posture"] = sdk::toString(a.state.posture);
  }
  if (Json g = targetRecord(a.state.gaze_target, a.state.gaze_entity); !g.is_null()) j["gaze"] = g;
  if (a.state.pointing) j["pointing"] = pointingRecord(a.state.pointing);
  if (a.kind == EntityKind::Robot) {
    if (!a.urdf.empty()) j["urdf"] = std::filesystem::absolute(a.urdf).lexically_normal().string();
    if (!a.joints.empty()) j["joints"] = a.joints;
    if (a.camera) {
      Json c = Json::object();
      if (!a.camera->link.empty()) c["link"] = a.camera->link;
      c["pose"] = poseRecord(a.camera->offset);
      c["fov"] = {a.camera->fov_h, a.camera->fov_v};
      c["foa"] = {a.camera->foa_h, a.camera->foa_v};
      j["camera"] = c;
    }
    if (!a.end_effectors.empty()) j["end_effectors"] = a.end_effectors;
  }
  return j;
}

Json objectRecord(const ObjectSpec& o) {
  Json j{{"id", o.id}, {"shape", shapeRecord(o.shape)}, {"pose", poseRecord(o.pose)}};
  if (!o.movable) j["movable"] = false;
  if (o.color) j["color"] = vec(*o.color);
  return j;
}

template <class T>
auto findItem(std::vector<PerceptionUpdate::Item<T>>& items, const EntityId& id) {
  return std::find_if(items.begin(), items.end(), [&](const auto& item) {
    if constexpr (std::is_same_v<T, EntityId>) return item.value == id;
    else if constexpr (std::is_same_v<T, std::pair<EntityId, Pose>>) return item.value.first == id;
    else return item.value.id == id;
  });
}

// A later report of an agent's state over an earlier one.
void fold(AgentUpdate& into, const AgentUpdate& later) {
  if (later.gaze_set) {
    into.gaze_set = true;
    into.gaze = later.gaze;
    into.gaze_entity = later.gaze_entity;
  }
  if (later.pointing_set) {
    into.pointing_set = true;
    into.pointing = later.pointing;
  }
  for (const auto& [name, value] : later.joints) into.joints[name] = value;
  if (later.posture) into.posture = later.posture;
}

}  // namespace

Json poseRecord(const Pose& pose) {
  Json j{{"xyz", vec(pose.translation())}};
  if (!pose.linear().isIdentity(0.0)) {
    const Eigen::Quaterniond q(pose.linear());
    j["quat"] = {q.x(), q.y(), q.z(), q.w()};
  }
  return j;
}

Json shapeRecord(const Shape& shape) {
  return std::visit(
      Overloaded{[](const sdk::NoShape&) -> Json { return nullptr; },
                 [](const sdk::BoxShape& b) -> Json { return {{"box", vec(b.size)}}; },
                 [](const sdk::CylinderShape& c) -> Json { return {{"cylinder", {c.radius, c.height}}}; },
                 [](const sdk::SphereShape& s) -> Json { return {{"sphere", s.radius}}; },
                 [](const sdk::MeshShape& m) -> Json {
                   // A mesh read from a file is read from it again; one given inline is kept whole.
                   if (!m.path.empty() && m.path != "inline")
                     return {{"mesh", std::filesystem::absolute(m.path).lexically_normal().string()}, {"scale", m.scale}};
                   Json vertices = Json::array(), triangles = Json::array();
                   for (const auto& v : m.vertices) vertices.push_back(vec(v));
                   for (const auto& t : m.triangles) triangles.push_back({t[0], t[1], t[2]});
                   return {{"mesh", {{"vertices", std::move(vertices)}, {"triangles", std::move(triangles)}}}};
                 }},
      shape);
}

AgentSpec* PerceptionRecorder::addedAgent(const EntityId& id) {
  auto it = findItem(pending_.add_agents, id);
  return it == pending_.add_agents.end() ? nullptr : &it->value;
}

ObjectSpec* PerceptionRecorder::addedObject(const EntityId& id) {
  auto it = findItem(pending_.add_objects, id);
  return it == pending_.add_objects.end() ? nullptr : &it->value;
}

void PerceptionRecorder::add(const PerceptionUpdate& u) {
  for (const auto& item : u.remove) {
    const EntityId& id = item.value;
    if (auto a = findItem(pending_.add_agents, id); a != pending_.add_agents.end()) {
      pending_.add_agents.erase(a);  // added since the last update: as if never reported
    } else if (auto o = findItem(pending_.add_objects, id); o != pending_.add_objects.end()) {
      pending_.add_objects.erase(o);
    } else {
      if (auto m = findItem(pending_.moves, id); m != pending_.moves.end()) pending_.moves.erase(m);
      if (auto g = findItem(pending_.agents, id); g != pending_.agents.end()) pending_.agents.erase(g);
      pending_.remove.push_back(item);
    }
    std::erase_if(informs_, [&](const auto& i) { return i.first == id || i.second == id; });
  }
  for (const auto& item : u.add_agents) pending_.add_agents.push_back(item);
  for (const auto& item : u.add_objects) pending_.add_objects.push_back(item);
  for (const auto& item : u.moves) {
    const auto& [id, pose] = item.value;
    if (AgentSpec* a = addedAgent(id)) a->pose = pose;
    else if (ObjectSpec* o = addedObject(id)) o->pose = pose;
    else if (auto m = findItem(pending_.moves, id); m != pending_.moves.end()) m->value.second = pose;
    else pending_.moves.push_back(item);
  }
  for (const auto& item : u.agents) {
    const AgentUpdate& later = item.value;
    if (AgentSpec* a = addedAgent(later.id)) {
      if (later.gaze_set) {
        a->state.gaze_target = later.gaze;
        a->state.gaze_entity = later.gaze_entity;
      }
      if (later.pointing_set) a->state.pointing = later.pointing;
      for (const auto& [name, value] : later.joints) a->joints[name] = value;
      if (later.posture) a->state.posture = *later.posture;
    } else if (auto g = findItem(pending_.agents, later.id); g != pending_.agents.end()) {
      fold(g->value, later);
    } else {
      pending_.agents.push_back(item);
    }
  }
}

void PerceptionRecorder::inform(const EntityId& agent, const EntityId& object) {
  if (std::find(informs_.begin(), informs_.end(), std::make_pair(agent, object)) == informs_.end())
    informs_.emplace_back(agent, object);
}

void PerceptionRecorder::clear() {
  pending_ = {};
  informs_.clear();
}

Json PerceptionRecorder::take(double at, const std::string& label) {
  Json step{{"at", at}, {"label", label}};
  if (!pending_.remove.empty()) {
    Json remove = Json::array();
    for (const auto& item : pending_.remove) remove.push_back(item.value);
    step["remove"] = std::move(remove);
  }
  if (!pending_.add_agents.empty() || !pending_.add_objects.empty()) {
    Json add = Json::array();
    for (const auto& item : pending_.add_agents) add.push_back(agentRecord(item.value));
    for (const auto& item : pending_.add_objects) add.push_back(objectRecord(item.value));
    step["add"] = std::move(add);
  }
  if (!pending_.moves.empty()) {
    Json move = Json::object();
    for (const auto& item : pending_.moves) move[item.value.first] = poseRecord(item.value.second);
    step["move"] = std::move(move);
  }
  if (!pending_.agents.empty()) {
    Json agents = Json::object();
    for (const auto& item : pending_.agents) {
      const AgentUpdate& a = item.value;
      Json j = Json::object();
      if (a.gaze_set) j["gaze"] = targetRecord(a.gaze, a.gaze_entity);
      if (a.pointing_set) j["pointing"] = pointingRecord(a.pointing);
      if (!a.joints.empty()) j["joints"] = a.joints;
      if (a.posture) j["posture"] = sdk::toString(*a.posture);
      agents[a.id] = std::move(j);
    }
    step["agents"] = std::move(agents);
  }
  if (!informs_.empty()) {
    std::map<EntityId, std::vector<EntityId>> by_agent;
    for (const auto& [agent, object] : informs_) by_agent[agent].push_back(object);
    step["inform"] = by_agent;
  }
  clear();
  return step;
}

}  // namespace vantage::core

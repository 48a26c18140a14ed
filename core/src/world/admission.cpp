#include "world/admission.hpp"

#include <map>
#include <optional>
#include <set>

#include "vantage/bounds.hpp"
#include "vantage/error.hpp"
#include "world/bodies.hpp"
#include "world/mesh_loader.hpp"

namespace vantage::core {
namespace {

// An entity built from a spec and checked, ready to enter the scene: meshes loaded, a
// robot's model read and matched against what the spec names.
Entity prepareObject(const ObjectSpec& object, const std::string& field, const MeshLimits& limits) {
  if (const std::string p = bounds::id(object.id); !p.empty()) throw UpdateError(field + ".id", p);
  if (const std::string p = bounds::pose(object.pose); !p.empty())
    throw UpdateError(field + ".pose", "object '" + object.id + "': the pose " + p);
  if (const std::string p = bounds::shape(object.shape); !p.empty())
    throw UpdateError(field + ".shape", "object '" + object.id + "': " + p);
  if (object.color && !((object.color->array() >= 0.0).all() && (object.color->array() <= 1.0).all()))
    throw UpdateError(field + ".color", "object '" + object.id + "': a colour is red, green and blue, each from 0 to 1");
  Entity e;
  e.id = object.id;
  e.kind = EntityKind::Object;
  e.pose = object.pose;
  e.movable = object.movable;
  e.color = object.color;
  e.shape = object.shape;
  if (auto* mesh = std::get_if<sdk::MeshShape>(&e.shape); mesh && mesh->triangles.empty()) {
    try {
      e.shape = loadMesh(mesh->path, mesh->scale, limits);  // a bad file is an InputError naming it
    } catch (InputError& error) {
      error.setField(field + ".shape.mesh");
      throw;
    }
  }
  return e;
}

Entity prepareAgent(const AgentSpec& agent, const std::string& field, const MeshLimits& limits) {
  if (const std::string p = bounds::id(agent.id); !p.empty()) throw UpdateError(field + ".id", p);
  if (!sdk::isAgent(agent.kind)) throw UpdateError(field + ".kind", "agent '" + agent.id + "' must be a human or a robot");
  if (const std::string p = bounds::pose(agent.pose); !p.empty())
    throw UpdateError(field + ".pose", "agent '" + agent.id + "': the pose " + p);
  const bool human = agent.kind == EntityKind::Human;
  if (human)
    if (const std::string p = bounds::humanHeight(agent.state.height); !p.empty())
      throw UpdateError(field + ".height", p);
  if (agent.state.gaze_target)
    if (const std::string p = bounds::position(*agent.state.gaze_target); !p.empty())
      throw UpdateError(field + ".gaze.target", "the gaze target of '" + agent.id + "' " + p);
  if (const auto& pointing = agent.state.pointing) {
    if (human)
      if (const std::string p = bounds::humanHand(pointing->hand); !p.empty()) throw UpdateError(field + ".pointing.hand", p);
    if (pointing->target_entity.empty())
      if (const std::string p = bounds::position(pointing->target); !p.empty())
        throw UpdateError(field + ".pointing.target", "the pointing target of '" + agent.id + "' " + p);
  }
  if (!human && !agent.urdf.empty())
    if (const std::string p = bounds::path(agent.urdf); !p.empty()) throw UpdateError(field + ".urdf", "the URDF path " + p);
  if (agent.camera)
    if (const bounds::PartProblem p = bounds::camera(*agent.camera)) throw UpdateError(field + ".camera." + p.field, p.reason);
  if (human && (agent.camera || !agent.urdf.empty() || !agent.joints.empty() || !agent.end_effectors.empty()))
    throw UpdateError(field, "agent '" + agent.id + "' is a human: only a robot has a URDF, joints, a camera or end effectors");
  if (!human && agent.urdf.empty()) {
    if (agent.camera && !agent.camera->link.empty())
      throw UpdateError(field + ".camera.link", "a camera link needs the robot's 'urdf'");
    if (!agent.joints.empty()) throw UpdateError(field + ".joints", "joints need the robot's 'urdf'");
    if (!agent.end_effectors.empty()) throw UpdateError(field + ".end_effectors", "end effectors need the robot's 'urdf'");
  }
  Entity e;
  e.id = agent.id;
  e.kind = agent.kind;
  e.pose = agent.pose;
  e.movable = true;
  e.agent = agent.state;
  e.agent_spec = agent;
  if (agent.kind == EntityKind::Robot && !agent.urdf.empty()) {
    try {
      e.robot = RobotModel::load(agent.urdf, limits);  // a bad file is an InputError naming it
    } catch (InputError& error) {
      error.setField(field + ".urdf");
      throw;
    }
    try {
      checkRobotSpec(*e.robot, agent);
    } catch (const UpdateError& error) {
      throw UpdateError(field + "." + error.field(), error.message());
    }
  }
  return e;
}

}  // namespace

std::string itemField(const std::string& given, const char* list, std::size_t index) {
  return given.empty() ? std::string(list) + "[" + std::to_string(index) + "]" : given;
}

AdmittedUpdate admit(const Scene& scene, const PerceptionUpdate& update, const MeshLimits& limits) {
  // What the scene will hold after each stage, to check later items against earlier ones:
  // the scene less what this update removes plus what it adds, an overlay (a copy of the
  // scene per update would make loading n objects one by one quadratic).
  std::set<EntityId> removed;
  std::map<EntityId, std::pair<EntityKind, const RobotModel*>> admitted;
  auto kindOf = [&](const EntityId& id) -> std::optional<EntityKind> {
    if (auto it = admitted.find(id); it != admitted.end()) return it->second.first;
    if (removed.count(id) || !scene.contains(id)) return std::nullopt;
    return scene.kind(id);
  };
  auto robotOf = [&](const EntityId& id) -> const RobotModel* {
    if (auto it = admitted.find(id); it != admitted.end()) return it->second.second;
    return scene.entity(id).robot.get();
  };
  for (std::size_t i = 0; i < update.remove.size(); ++i) {
    const auto& item = update.remove[i];
    const std::string field = itemField(item.field, "remove", i);
    if (!kindOf(item.value)) throw UpdateError(field, "no entity '" + item.value + "' in the scene");
    removed.insert(item.value);
  }
  AdmittedUpdate out;
  out.update_ = &update;
  std::vector<Entity>& added = out.added_;
  auto take = [&](Entity e, const std::string& field) {
    if (kindOf(e.id)) throw UpdateError(field + ".id", "'" + e.id + "' is already in the scene");
    admitted[e.id] = {e.kind, e.robot.get()};
    added.push_back(std::move(e));
  };
  for (std::size_t i = 0; i < update.add_agents.size(); ++i) {
    const std::string field = itemField(update.add_agents[i].field, "add", i);
    take(prepareAgent(update.add_agents[i].value, field, limits), field);
  }
  for (std::size_t i = 0; i < update.add_objects.size(); ++i) {
    const std::string field = itemField(update.add_objects[i].field, "add", update.add_agents.size() + i);
    take(prepareObject(update.add_objects[i].value, field, limits), field);
  }
  // An added agent may look or point at what the same update adds after it.
  for (std::size_t i = 0; i < update.add_agents.size(); ++i) {
    const sdk::AgentState& state = update.add_agents[i].value.state;
    const std::string field = itemField(update.add_agents[i].field, "add", i);
    if (!state.gaze_entity.empty() && !kindOf(state.gaze_entity))
      throw UpdateError(field + ".gaze.target", "no entity '" + state.gaze_entity + "' to look at");
    if (state.pointing && !state.pointing->target_entity.empty() && !kindOf(state.pointing->target_entity))
      throw UpdateError(field + ".pointing.target", "no entity '" + state.pointing->target_entity + "' to point at");
  }
  for (std::size_t i = 0; i < update.moves.size(); ++i) {
    const auto& [id, pose] = update.moves[i].value;
    const std::string field = itemField(update.moves[i].field, "move", i);
    if (!kindOf(id)) throw UpdateError(field, "no entity '" + id + "' in the scene");
    if (const std::string p = bounds::pose(pose); !p.empty()) throw UpdateError(field, "the pose of '" + id + "' " + p);
  }
  for (std::size_t i = 0; i < update.agents.size(); ++i) {
    const AgentUpdate& a = update.agents[i].value;
    const std::string field = itemField(update.agents[i].field, "agents", i);
    const std::optional<EntityKind> kind = kindOf(a.id);
    if (!kind || !sdk::isAgent(*kind)) throw UpdateError(field, "no agent '" + a.id + "' in the scene");
    if (a.gaze_set && a.gaze)
      if (const std::string p = bounds::position(*a.gaze); !p.empty())
        throw UpdateError(field + ".gaze", "the gaze target of '" + a.id + "' " + p);
    if (a.gaze_set && !a.gaze_entity.empty() && !kindOf(a.gaze_entity))
      throw UpdateError(field + ".gaze.target", "no entity '" + a.gaze_entity + "' to look at");
    if (a.pointing_set && a.pointing && !a.pointing->target_entity.empty() && !kindOf(a.pointing->target_entity))
      throw UpdateError(field + ".pointing.target", "no entity '" + a.pointing->target_entity + "' to point at");
    if (a.pointing_set && a.pointing && a.pointing->target_entity.empty())
      if (const std::string p = bounds::position(a.pointing->target); !p.empty())
        throw UpdateError(field + ".pointing", "the pointing target of '" + a.id + "' " + p);
    if (a.pointing_set && a.pointing && *kind == EntityKind::Human)
      if (const std::string p = bounds::humanHand(a.pointing->hand); !p.empty()) throw UpdateError(field + ".pointing.hand", p);
    if (a.posture && *kind != EntityKind::Human)
      throw UpdateError(field + ".posture", "'" + a.id + "' is not a human: only a human has a posture");
    if (!a.joints.empty() && *kind != EntityKind::Robot)
      throw UpdateError(field + ".joints", "'" + a.id + "' is not a robot: it has no joints");
    for (const auto& [name, value] : a.joints) {
      const RobotModel* model = robotOf(a.id);
      if (!model) throw UpdateError(field + ".joints." + name, "'" + a.id + "' has no URDF: it has no joints");
      if (const std::string problem = jointValueProblem(*model, name, value); !problem.empty())
        throw UpdateError(field + ".joints." + name, problem);
    }
  }
  return out;
}

void AdmittedUpdate::applyTo(Scene& scene, const std::function<void(const EntityId&)>& before_remove) && {
  for (const auto& item : update_->remove) {
    if (before_remove) before_remove(item.value);
    scene.remove(item.value);
  }
  for (auto& e : added_) scene.add(std::move(e));
  for (const auto& item : update_->moves) scene.setPose(item.value.first, item.value.second);
  for (const auto& item : update_->agents) {
    const AgentUpdate& a = item.value;
    if (a.gaze_set) scene.setGaze(a.id, a.gaze, a.gaze_entity);
    if (a.pointing_set) scene.setPointing(a.id, a.pointing);
    if (!a.joints.empty()) scene.setJoints(a.id, a.joints);
    if (a.posture) scene.setPosture(a.id, *a.posture);
  }
}

}  // namespace vantage::core

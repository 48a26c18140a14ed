#include "foxglove_scene.hpp"

#include <cmath>

namespace vantage::serve {
namespace {

constexpr double kPi = 3.14159265358979323846;

Json stamp(double time) {
  const double t = std::max(0.0, time);
  const auto sec = static_cast<std::int64_t>(std::floor(t));
  const auto nsec = static_cast<std::int64_t>(std::llround((t - static_cast<double>(sec)) * 1e9)) % 1000000000;
  return Json{{"sec", sec}, {"nsec", nsec}};
}

Json point(const Vec3& p) { return Json{{"x", p.x()}, {"y", p.y()}, {"z", p.z()}}; }
Json color(double r, double g, double b, double a) { return Json{{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }
Json identityPose() {
  return Json{{"position", point(Vec3::Zero())}, {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}, {"w", 1.0}}}};
}

// Distinct colours for agents, so each one's fields and rays can be told apart.
Json agentColor(std::size_t index, double alpha) {
  static const double kPalette[][3] = {{0.95, 0.55, 0.10}, {0.20, 0.60, 0.95}, {0.30, 0.80, 0.35},
                                       {0.85, 0.30, 0.75}, {0.95, 0.85, 0.20}, {0.40, 0.85, 0.85}};
  const auto& c = kPalette[index % 6];
  return color(c[0], c[1], c[2], alpha);
}

// An object's own colour, the same for an id in every session: a hue from a hash of the id,
// saturated for what can move, muted for furniture.
Json objectColor(const EntityId& id, bool movable) {
  std::uint32_t h = 2166136261u;  // FNV-1a
  for (unsigned char c : id) h = (h ^ c) * 16777619u;
  const double hue = (h % 360) / 60.0, sat = movable ? 0.65 : 0.25, val = movable ? 0.90 : 0.62;
  const double c = val * sat, x = c * (1 - std::abs(std::fmod(hue, 2.0) - 1)), m = val - c;
  const int sector = static_cast<int>(hue) % 6;
  const double rgb[6][3] = {{c, x, 0}, {x, c, 0}, {0, c, x}, {0, x, c}, {x, 0, c}, {c, 0, x}};
  return color(rgb[sector][0] + m, rgb[sector][1] + m, rgb[sector][2] + m, 1.0);
}

Json entity(const std::string& id, const std::string& frame, double time, const std::vector<std::pair<std::string, std::string>>& meta) {
  Json metadata = Json::array();
  for (const auto& [k, v] : meta) metadata.push_back({{"key", k}, {"value", v}});
  return Json{{"timestamp", stamp(time)}, {"frame_id", frame}, {"id", id}, {"lifetime", {{"sec", 0}, {"nsec", 0}}},
              {"frame_locked", true}, {"metadata", std::move(metadata)}, {"arrows", Json::array()},
              {"cubes", Json::array()}, {"spheres", Json::array()}, {"cylinders", Json::array()},
              {"lines", Json::array()}, {"triangles", Json::array()}, {"texts", Json::array()},
              {"models", Json::array()}};
}

// Adds @p shape, centred in the entity's frame, to @p e.
void addShape(Json& e, const Shape& shape, const Json& c) {
  if (const auto* b = std::get_if<sdk::BoxShape>(&shape)) {
    e["cubes"].push_back({{"pose", identityPose()}, {"size", point(b->size)}, {"color", c}});
  } else if (const auto* cyl = std::get_if<sdk::CylinderShape>(&shape)) {
    e["cylinders"].push_back({{"pose", identityPose()},
                              {"size", point({2 * cyl->radius, 2 * cyl->radius, cyl->height})},
                              {"bottom_scale", 1.0}, {"top_scale", 1.0}, {"color", c}});
  } else if (const auto* s = std::get_if<sdk::SphereShape>(&shape)) {
    e["spheres"].push_back({{"pose", identityPose()}, {"size", point(Vec3::Constant(2 * s->radius))}, {"color", c}});
  } else if (const auto* m = std::get_if<sdk::MeshShape>(&shape)) {
    Json points = Json::array(), indices = Json::array();
    for (const auto& v : m->vertices) points.push_back(point(v));
    for (const auto& t : m->triangles)
      for (auto i : t) indices.push_back(i);
    e["triangles"].push_back({{"pose", identityPose()}, {"points", std::move(points)}, {"color", c},
                              {"colors", Json::array()}, {"indices", std::move(indices)}});
  }
}

Vec3 direction(double yaw, double pitch) {
  return {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
}

// The outline of a view's field as line segments in the view's frame (looking along +x), at
// @p depth: a spherical rectangle or a cone, with lines from the apex to its corners.
Json fieldLines(const sdk::ViewField& field, double depth, const Json& c) {
  Json points = Json::array();
  auto segment = [&](const Vec3& a, const Vec3& b) {
    points.push_back(point(a));
    points.push_back(point(b));
  };
  constexpr int kArc = 16;
  const double h = field.horizontal_deg * kPi / 360.0;  // half angles
  if (field.shape == sdk::ViewField::Shape::Cone) {
    Vec3 previous;
    for (int i = 0; i <= 2 * kArc; ++i) {
      const double a = 2 * kPi * i / (2 * kArc);
      const Vec3 d = depth * Vec3(std::cos(h), std::sin(h) * std::cos(a), std::sin(h) * std::sin(a));
      if (i > 0) segment(previous, d);
      if (i % (kArc / 2) == 0 && i < 2 * kArc) segment(Vec3::Zero(), d);
      previous = d;
    }
  } else {
    const double v = field.vertical_deg * kPi / 360.0;
    const Vec3 corners[4] = {direction(h, v), direction(-h, v), direction(-h, -v), direction(h, -v)};
    for (const auto& corner : corners) segment(Vec3::Zero(), depth * corner);
    for (int i = 0; i < kArc; ++i) {  // the four edges as arcs
      const double t0 = -1.0 + 2.0 * i / kArc, t1 = -1.0 + 2.0 * (i + 1) / kArc;
      segment(depth * direction(h * t0, v), depth * direction(h * t1, v));
      segment(depth * direction(h * t0, -v), depth * direction(h * t1, -v));
      segment(depth * direction(h, v * t0), depth * direction(h, v * t1));
      segment(depth * direction(-h, v * t0), depth * direction(-h, v * t1));
    }
  }
  return Json{{"type", 2}, {"pose", identityPose()}, {"thickness", 2.0}, {"scale_invariant", true},
              {"points", std::move(points)}, {"color", c}, {"colors", Json::array()}, {"indices", Json::array()}};
}

Json arrow(double length, const Json& c) {
  return Json{{"pose", identityPose()}, {"shaft_length", std::max(0.0, length - 0.06)}, {"shaft_diameter", 0.012},
              {"head_length", 0.06}, {"head_diameter", 0.03}, {"color", c}};
}

std::string shapeKey(const void* p) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%p", p);
  return buf;
}

struct Built {
  std::vector<Json> entities;
  std::string signature;
};

std::string partName(std::map<std::string, int>& seen, const std::string& name) {
  const int n = seen[name]++;
  return n ? name + "#" + std::to_string(n) : name;
}

// What an entity's SceneEntities depend on (not its pose, which /tf carries): compared before
// anything is built, so an unchanged mesh costs nothing.
std::string signature(const EntityState& s) {
  if (!sdk::isAgent(s.kind)) return std::to_string(s.shape_revision);  // a colour comes with the shape (add)
  std::string out;
  std::map<std::string, int> seen;
  for (const auto& part : s.parts) out += partName(seen, part.name) + "=" + shapeKey(part.shape.get()) + ";";
  char buf[128];
  for (const auto* vp : {&s.eyes, &s.attention, &s.pointing}) {
    if (!*vp) {
      out += "-;";
      continue;
    }
    std::snprintf(buf, sizeof buf, "%d:%g:%g;", static_cast<int>((*vp)->field.shape), (*vp)->field.horizontal_deg,
                  (*vp)->field.vertical_deg);
    out += buf;
  }
  const double gaze = s.eyes && s.agent.gaze_target ? (*s.agent.gaze_target - s.eyes->pose.translation()).norm() : 1.0;
  const double pointing =
      s.pointing && s.agent.pointing ? (s.agent.pointing->target - s.pointing->pose.translation()).norm() : 0.0;
  std::snprintf(buf, sizeof buf, "gaze:%.3f;pointing:%.3f;label:%.3f", gaze, pointing,
                s.box.max.z() - s.pose.translation().z());
  return out + buf;
}

// The SceneEntities of one entity and what their geometry depends on.
Built build(const EntityState& s, std::size_t agent_index, double time) {
  Built out;
  const char* kind = sdk::toString(s.kind);
  if (!sdk::isAgent(s.kind)) {
    Json e = entity(s.id, s.id, time, {{"kind", kind}, {"movable", s.movable ? "true" : "false"}});
    addShape(e, *s.shape, s.color ? color(s.color->x(), s.color->y(), s.color->z(), 1.0) : objectColor(s.id, s.movable));
    const double top = s.box.max.z() - s.pose.translation().z() + 0.06;
    Json label_pose = identityPose();
    label_pose["position"]["z"] = top;
    e["texts"].push_back({{"pose", label_pose}, {"billboard", true}, {"font_size", 14.0}, {"scale_invariant", true},
                          {"color", color(1, 1, 1, 1)}, {"text", s.id}});
    out.entities.push_back(std::move(e));
    return out;
  }
  std::map<std::string, int> seen;
  for (const auto& part : s.parts) {
    const std::string name = partName(seen, part.name);
    const std::string frame = FoxgloveScene::partFrame(s.id, name);
    Json e = entity(frame, frame, time, {{"kind", kind}, {"agent", s.id}, {"part", name}});
    addShape(e, *part.shape, s.kind == EntityKind::Human ? color(0.85, 0.70, 0.60, 1.0) : color(0.90, 0.90, 0.92, 1.0));
    out.entities.push_back(std::move(e));
  }
  // A robot without an arm model (a sensor head, a mobile base): a column up to its camera and
  // a head there, as a person has a body, so that it is seen where it is.
  if (s.parts.empty() && s.kind == EntityKind::Robot) {
    const Pose to_base = s.pose.inverse();
    const Vec3 head = s.eyes ? Vec3(to_base * s.eyes->pose.translation()) : Vec3(0, 0, 1.2);
    const double height = std::max(0.2, head.z() - 0.1);
    const std::string frame = FoxgloveScene::partFrame(s.id, "body");
    Json e = entity(frame, s.id, time, {{"kind", kind}, {"agent", s.id}, {"part", "body"}});
    Json column = identityPose(), top = identityPose();
    column["position"] = point({head.x(), head.y(), height / 2});
    top["position"] = point(head);
    const Json grey = color(0.62, 0.66, 0.72, 1.0);
    e["cylinders"].push_back({{"pose", column}, {"size", point({0.24, 0.24, height})}, {"bottom_scale", 1.0},
                              {"top_scale", 1.0}, {"color", grey}});
    e["cubes"].push_back({{"pose", top}, {"size", point({0.16, 0.24, 0.14})}, {"color", color(0.35, 0.38, 0.44, 1.0)}});
    out.entities.push_back(std::move(e));
  }
  auto view = [&](const char* name, const std::optional<sdk::Viewpoint>& vp, double depth, double alpha) {
    if (!vp) return;
    const std::string frame = FoxgloveScene::partFrame(s.id, name);
    Json e = entity(frame, frame, time, {{"kind", "view"}, {"agent", s.id}, {"view", name}});
    e["lines"].push_back(fieldLines(vp->field, depth, agentColor(agent_index, alpha)));
    out.entities.push_back(std::move(e));
  };
  view("eyes", s.eyes, 1.0, 0.5);
  view("attention", s.attention, 1.6, 0.9);
  view("pointing", s.pointing, 1.2, 0.9);
  // Gaze: an arrow along the eyes' axis to the gaze target (1 m without one).
  if (s.eyes) {
    const double length = s.agent.gaze_target ? (*s.agent.gaze_target - s.eyes->pose.translation()).norm() : 1.0;
    const std::string frame = FoxgloveScene::partFrame(s.id, "eyes");
    Json e = entity(frame + "/gaze", frame, time, {{"kind", "gaze"}, {"agent", s.id}});
    e["arrows"].push_back(arrow(length, agentColor(agent_index, 1.0)));
    out.entities.push_back(std::move(e));
  }
  if (s.pointing && s.agent.pointing) {
    const double length = (s.agent.pointing->target - s.pointing->pose.translation()).norm();
    const std::string frame = FoxgloveScene::partFrame(s.id, "pointing");
    Json e = entity(frame + "/ray", frame, time, {{"kind", "pointing"}, {"agent", s.id}});
    e["arrows"].push_back(arrow(length, agentColor(agent_index, 1.0)));
    out.entities.push_back(std::move(e));
  }
  Json label = entity(s.id, s.id, time, {{"kind", kind}, {"agent", s.id}});
  Json label_pose = identityPose();
  label_pose["position"]["z"] = s.box.max.z() - s.pose.translation().z() + 0.1;
  label["texts"].push_back({{"pose", label_pose}, {"billboard", true}, {"font_size", 16.0}, {"scale_invariant", true},
                            {"color", agentColor(agent_index, 1.0)}, {"text", s.id}});
  out.entities.push_back(std::move(label));
  return out;
}

std::map<EntityId, std::size_t> agentIndices(const std::vector<EntityState>& scene) {
  std::map<EntityId, std::size_t> out;
  for (const auto& s : scene)
    if (sdk::isAgent(s.kind)) out.emplace(s.id, out.size());
  return out;
}

void addFrames(Json& transforms, const EntityState& s, double time) {
  auto frame = [&](const std::string& child, const Pose& pose) {
    const Eigen::Quaterniond q(pose.linear());
    transforms.push_back({{"timestamp", stamp(time)}, {"parent_frame_id", "world"}, {"child_frame_id", child},
                          {"translation", point(pose.translation())},
                          {"rotation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}});
  };
  frame(s.id, s.pose);
  if (!sdk::isAgent(s.kind)) return;
  std::map<std::string, int> seen;
  for (const auto& part : s.parts) frame(FoxgloveScene::partFrame(s.id, partName(seen, part.name)), part.pose);
  if (s.eyes) frame(FoxgloveScene::partFrame(s.id, "eyes"), s.eyes->pose);
  if (s.attention) frame(FoxgloveScene::partFrame(s.id, "attention"), s.attention->pose);
  if (s.pointing) frame(FoxgloveScene::partFrame(s.id, "pointing"), s.pointing->pose);
}

}  // namespace

Json FoxgloveScene::fullScene(const std::vector<EntityState>& scene, double time) const {
  Json entities = Json::array();
  const auto indices = agentIndices(scene);
  for (const auto& s : scene) {
    auto it = indices.find(s.id);
    for (auto& e : build(s, it == indices.end() ? 0 : it->second, time).entities) entities.push_back(std::move(e));
  }
  Json deletions = Json::array({{{"timestamp", stamp(time)}, {"type", 1}, {"id", ""}}});
  return Json{{"deletions", std::move(deletions)}, {"entities", std::move(entities)}};
}

std::optional<Json> FoxgloveScene::sceneChanges(const std::vector<EntityState>& scene, double time) {
  Json entities = Json::array(), deletions = Json::array();
  const auto indices = agentIndices(scene);
  std::set<EntityId> present;
  for (const auto& s : scene) {
    present.insert(s.id);
    std::string sig = signature(s);
    Sent& sent = sent_[s.id];
    if (!sent.entities.empty() && sent.signature == sig) continue;
    auto it = indices.find(s.id);
    Built b = build(s, it == indices.end() ? 0 : it->second, time);
    b.signature = std::move(sig);
    std::set<std::string> now;
    for (auto& e : b.entities) {
      now.insert(e["id"].get<std::string>());
      entities.push_back(std::move(e));
    }
    for (const auto& old : sent.entities)
      if (!now.count(old)) deletions.push_back({{"timestamp", stamp(time)}, {"type", 0}, {"id", old}});
    sent.entities.assign(now.begin(), now.end());
    sent.signature = std::move(b.signature);
  }
  for (auto it = sent_.begin(); it != sent_.end();) {
    if (present.count(it->first)) {
      ++it;
      continue;
    }
    for (const auto& old : it->second.entities) deletions.push_back({{"timestamp", stamp(time)}, {"type", 0}, {"id", old}});
    it = sent_.erase(it);
  }
  if (entities.empty() && deletions.empty()) return std::nullopt;
  return Json{{"deletions", std::move(deletions)}, {"entities", std::move(entities)}};
}

Json FoxgloveScene::allTransforms(const std::vector<EntityState>& scene, double time) const {
  Json transforms = Json::array();
  for (const auto& s : scene) addFrames(transforms, s, time);
  return Json{{"transforms", std::move(transforms)}};
}

std::optional<Json> FoxgloveScene::transformChanges(const std::vector<EntityState>& scene, double time) {
  Json transforms = Json::array();
  std::set<EntityId> present;
  for (const auto& s : scene) {
    present.insert(s.id);
    auto [it, fresh] = transform_revisions_.emplace(s.id, s.revision);
    if (!fresh && it->second == s.revision) continue;
    it->second = s.revision;
    addFrames(transforms, s, time);
  }
  std::erase_if(transform_revisions_, [&](const auto& kv) { return !present.count(kv.first); });
  if (transforms.empty()) return std::nullopt;
  return Json{{"transforms", std::move(transforms)}};
}

}  // namespace vantage::serve

#include "vantage/scenario.hpp"

#include <filesystem>
#include <set>

#include "config/deployment_parse.hpp"
#include "world/mesh_loader.hpp"
#include "config/yaml_support.hpp"
#include "config/recording.hpp"
#include "world/admission.hpp"
#include "world/scene.hpp"

namespace vantage {
namespace {
namespace fs = std::filesystem;
using core::YamlReader;

// Records the line of @p n and of every node within it, named as errors name fields
// (`field.key`, `field[i]`).
void noteLines(const YAML::Node& n, const std::string& field, FieldLines& lines) {
  if (n.Mark().line >= 0) lines.lines.emplace(field, n.Mark().line + 1);
  if (n.IsMap()) {
    for (const auto& kv : n)
      if (kv.first.IsScalar()) noteLines(kv.second, field + "." + kv.first.Scalar(), lines);
  } else if (n.IsSequence()) {
    // Not inside a list of lists (an inline mesh's vertices and triangles): no error names
    // one of its numbers, and a large mesh would file a line for each.
    for (std::size_t i = 0; i < n.size(); ++i)
      if (!n[i].IsSequence()) noteLines(n[i], field + "[" + std::to_string(i) + "]", lines);
  }
}

class ScenarioParser {
 public:
  explicit ScenarioParser(const std::string& path)
      : r_(path), dir_(fs::path(path).parent_path().string()) {}
  // For a recording's steps, named @p source: its paths are absolute, its limits given.
  ScenarioParser(const std::string& source, const MeshLimits& limits) : r_(source), mesh_limits_(limits) {}

  std::vector<ScenarioStep> parseSteps(const YAML::Node& steps) {
    std::vector<ScenarioStep> out;
    for (std::size_t i = 0; i < steps.size(); ++i) out.push_back(step(steps[i], "steps[" + std::to_string(i) + "]", i));
    return out;
  }
  Shape parseShape(const YAML::Node& n) { return shape(n, "shape"); }

  Scenario parse() {
    const YAML::Node root = r_.load();
    r_.checkTopLevel(root, "scenario", {"format", "name", "self", "deployment", "settings", "agents", "objects", "steps",
                        "import"});
    if (!root["format"]) r_.fail(root, "format", "missing (expected 'format: vantage-scenario/1')");
    if (r_.str(root["format"], "format") != "vantage-scenario/1")
      r_.fail(root["format"], "format", "expected 'vantage-scenario/1', got '" + root["format"].Scalar() + "'");

    Scenario s;
    s.file = r_.file();
    if (root["name"]) s.name = r_.str(root["name"], "name");
    if (root["deployment"]) {
      const std::string dep = resolve(r_.str(root["deployment"], "deployment"));
      if (const auto why = YamlReader::fileProblem(dep, "deployment file"); !why.empty()) r_.fail(root["deployment"], "deployment", why);
      s.deployment = loadDeployment(dep);
    }
    if (const YAML::Node settings = root["settings"]) {
      r_.checkKeys(settings, "settings", {"plugins", "relations", "builtin_rules", "rules", "ontology", "mirror",
                                              "asserted_predicates", "visibility", "beliefs", "meshes", "history", "scheduling"});
      Deployment over;
      over.file = r_.file();
      core::parseDeploymentKeys(r_, settings, dir_, over);
      if (s.deployment.file.empty()) s.deployment.file = r_.file();
      s.deployment.merge(over);
    }
    mesh_limits_ = s.deployment.meshLimits();

    if (const YAML::Node agents = root["agents"]) {
      r_.expectSequence(agents, "agents");
      for (std::size_t i = 0; i < agents.size(); ++i) {
        s.agents.push_back(agent(agents[i], "agents[" + std::to_string(i) + "]"));
        declare(s.agents.back().id, true);
        noteLines(agents[i], "agents[" + std::to_string(i) + "]", s.lines);
      }
    }
    if (const YAML::Node objects = root["objects"]) {
      r_.expectSequence(objects, "objects");
      for (std::size_t i = 0; i < objects.size(); ++i) {
        s.objects.push_back(object(objects[i], "objects[" + std::to_string(i) + "]"));
        declare(s.objects.back().id, false);
        noteLines(objects[i], "objects[" + std::to_string(i) + "]", s.lines);
      }
    }
    if (const YAML::Node imports = root["import"]) {
      r_.expectSequence(imports, "import");
      for (std::size_t i = 0; i < imports.size(); ++i) {
        const std::string field = "import[" + std::to_string(i) + "]";
        const YAML::Node item = imports[i];
        r_.checkKeys(item, field, {"file", "model"});
        if (!item["file"]) r_.fail(item, field, "missing 'file' (an .nq or .ttl file)");
        KnowledgeImport k;
        k.where = r_.where(item);
        k.path = resolve(r_.str(item["file"], field + ".file"));
        if (const auto why = YamlReader::fileProblem(k.path); !why.empty()) r_.fail(item["file"], field + ".file", why);
        const auto ext = fs::path(k.path).extension().string();
        if (ext != ".nq" && ext != ".ttl") r_.fail(item["file"], field + ".file", "expected an .nq or .ttl file");
        if (item["model"]) {
          k.model = r_.identifier(item["model"], field + ".model");
          if (!agents_.count(k.model))
            r_.fail(item["model"], field + ".model", "'" + k.model + "' is not an agent of the scenario");
        } else if (ext == ".ttl") {
          r_.fail(item, field, "a Turtle file holds one model: say which with 'model'");
        }
        s.imports.push_back(std::move(k));
      }
    }
    if (root["self"]) {
      const std::string self = r_.identifier(root["self"], "self");
      if (!agents_.count(self)) r_.fail(root["self"], "self", "'" + self + "' is not an agent of the scenario");
      s.self = self;
    } else {
      for (const auto& a : s.agents)
        if (a.kind == EntityKind::Robot && s.self.empty()) s.self = a.id;
      if (s.self.empty() && !s.agents.empty()) s.self = s.agents.front().id;
    }

    if (const YAML::Node steps = root["steps"]) {
      r_.expectSequence(steps, "steps");
      double last = -std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < steps.size(); ++i) {
        s.steps.push_back(step(steps[i], "steps[" + std::to_string(i) + "]", i));
        if (s.steps.back().at < last)
          r_.fail(steps[i]["at"], "steps[" + std::to_string(i) + "].at", "steps must be in time order");
        last = s.steps.back().at;
      }
    }
    return s;
  }

 private:
  std::string resolve(const std::string& p) const {
    fs::path path(p);
    if (path.is_relative()) path = fs::path(dir_) / path;
    return path.lexically_normal().string();
  }

  // Ids already in the scene are the admission's to refuse.
  void declare(const EntityId& id, bool agent) { (agent ? agents_ : objects_).insert(id); }

  // For what is not perception (inform, query): a perception update's ids are the
  // admission's to check.
  void expectKnown(const YAML::Node& n, const std::string& field, const EntityId& id) const {
    if (!agents_.count(id) && !objects_.count(id))
      r_.fail(n, field, "no entity '" + id + "' in the scene at this step");
  }

  Shape shape(const YAML::Node& n, const std::string& field) {
    r_.checkKeys(n, field, {"box", "cylinder", "sphere", "mesh", "scale"});
    const int kinds = (n["box"] ? 1 : 0) + (n["cylinder"] ? 1 : 0) + (n["sphere"] ? 1 : 0) + (n["mesh"] ? 1 : 0);
    if (kinds != 1) r_.fail(n, field, "give exactly one of box, cylinder, sphere or mesh");
    if (n["scale"] && !n["mesh"]) r_.fail(n["scale"], field + ".scale", "only a mesh takes a scale");
    if (n["box"]) {
      const YAML::Node b = n["box"];
      if (!b.IsSequence() || b.size() != 3) r_.fail(b, field + ".box", "expected a list of 3 numbers");
      return sdk::BoxShape{{r_.size(b[0], field + ".box[0]"), r_.size(b[1], field + ".box[1]"), r_.size(b[2], field + ".box[2]")}};
    }
    if (n["cylinder"]) {
      const YAML::Node c = n["cylinder"];
      if (!c.IsSequence() || c.size() != 2) r_.fail(c, field + ".cylinder", "expected [radius, height]");
      return sdk::CylinderShape{r_.size(c[0], field + ".cylinder[0]"), r_.size(c[1], field + ".cylinder[1]")};
    }
    if (n["sphere"]) return sdk::SphereShape{r_.size(n["sphere"], field + ".sphere")};
    if (n["mesh"].IsMap()) return inlineMesh(n["mesh"], field + ".mesh");
    const std::string given = r_.str(n["mesh"], field + ".mesh");
    if (const std::string problem = bounds::path(given); !problem.empty()) r_.fail(n["mesh"], field + ".mesh", "the path " + problem);
    const std::string file = resolve(given);
    const double scale = n["scale"] ? r_.size(n["scale"], field + ".scale") : 1.0;
    try {
      return core::loadMesh(file, scale, mesh_limits_);
    } catch (const InputError& e) {
      r_.fail(n["mesh"], field + ".mesh", e.what());
    }
  }

  // `mesh: {vertices: [[x, y, z]...], triangles: [[i, j, k]...]}`, in the object's frame.
  Shape inlineMesh(const YAML::Node& n, const std::string& field) const {
    r_.checkKeys(n, field, {"vertices", "triangles"});
    if (!n["vertices"] || !n["triangles"]) r_.fail(n, field, "an inline mesh gives 'vertices' and 'triangles'");
    const YAML::Node v = n["vertices"], t = n["triangles"];
    r_.expectSequence(v, field + ".vertices");
    r_.expectSequence(t, field + ".triangles");
    if (v.size() == 0 || t.size() == 0) r_.fail(n, field, "a mesh needs vertices and triangles");
    if (t.size() > mesh_limits_.max_triangles)
      r_.fail(t, field + ".triangles", std::to_string(t.size()) + " triangles: at most " +
                                           std::to_string(mesh_limits_.max_triangles) + " (meshes.max_triangles)");
    sdk::MeshShape mesh;
    mesh.path = "inline";
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string f = field + ".vertices[" + std::to_string(i) + "]";
      mesh.vertices.push_back(r_.vec3(v[i], f));
      if (mesh.vertices.back().cwiseAbs().maxCoeff() > bounds::kMaxSize)
        r_.fail(v[i], f, "a vertex lies within +-" + std::to_string(static_cast<int>(bounds::kMaxSize)) + " m of its origin");
    }
    for (std::size_t i = 0; i < t.size(); ++i) {
      const std::string f = field + ".triangles[" + std::to_string(i) + "]";
      if (!t[i].IsSequence() || t[i].size() != 3) r_.fail(t[i], f, "expected 3 vertex indices");
      std::array<std::uint32_t, 3> tri{};
      for (std::size_t k = 0; k < 3; ++k) {
        const double index = r_.number(t[i][k], f);
        if (index < 0 || index >= static_cast<double>(mesh.vertices.size()) || index != std::floor(index))
          r_.fail(t[i][k], f, "expected a vertex index below " + std::to_string(mesh.vertices.size()));
        tri[k] = static_cast<std::uint32_t>(index);
      }
      mesh.triangles.push_back(tri);
    }
    return mesh;
  }

  ObjectSpec object(const YAML::Node& n, const std::string& field) {
    r_.checkKeys(n, field, {"id", "shape", "pose", "movable", "color"});
    ObjectSpec o;
    if (!n["id"]) r_.fail(n, field, "missing 'id'");
    o.id = r_.identifier(n["id"], field + ".id");
    if (!n["shape"]) r_.fail(n, field, "missing 'shape'");
    o.shape = shape(n["shape"], field + ".shape");
    if (!n["pose"]) r_.fail(n, field, "missing 'pose'");
    o.pose = r_.pose(n["pose"], field + ".pose");
    if (n["movable"]) o.movable = r_.boolean(n["movable"], field + ".movable");
    if (n["color"]) {
      o.color = r_.vec3(n["color"], field + ".color");
      if (!(o.color->array() >= 0.0).all() || !(o.color->array() <= 1.0).all())
        r_.fail(n["color"], field + ".color", "a colour is [red, green, blue], each from 0 to 1");
    }
    return o;
  }

  std::optional<Vec3> gaze(const YAML::Node& n, const std::string& field) const {
    if (n.IsNull()) return std::nullopt;
    r_.checkKeys(n, field, {"target"});
    if (!n["target"]) r_.fail(n, field, "missing 'target'");
    if (n["target"].IsScalar()) return std::nullopt;  // an entity: see targetEntity
    return r_.vec3(n["target"], field + ".target");
  }

  // A target named by entity (`target: MUG`), followed as it moves; "" for a point.
  std::string targetEntity(const YAML::Node& n, const std::string& field) {
    if (!n.IsMap() || !n["target"] || !n["target"].IsScalar()) return "";
    return r_.identifier(n["target"], field + ".target");
  }

  std::optional<sdk::Pointing> pointing(const YAML::Node& n, const std::string& field, EntityKind kind) {
    if (n.IsNull()) return std::nullopt;
    r_.checkKeys(n, field, {"hand", "target"});
    sdk::Pointing p;
    p.hand = kind == EntityKind::Human ? "right" : "";
    if (n["hand"]) p.hand = r_.str(n["hand"], field + ".hand");
    if (!n["target"]) r_.fail(n, field, "missing 'target'");
    if (n["target"].IsScalar()) p.target_entity = targetEntity(n, field);
    else p.target = r_.vec3(n["target"], field + ".target");
    return p;
  }

  std::map<std::string, double> joints(const YAML::Node& n, const std::string& field) const {
    r_.expectMap(n, field);
    std::map<std::string, double> out;
    for (const auto& kv : n) out[r_.str(kv.first, field)] = r_.number(kv.second, field + "." + kv.first.Scalar());
    return out;
  }

  AgentSpec agent(const YAML::Node& n, const std::string& field) {
    r_.checkKeys(n, field, {"id", "kind", "pose", "height", "posture", "gaze", "pointing", "urdf", "joints", "camera",
                            "end_effectors"});
    AgentSpec a;
    if (!n["id"]) r_.fail(n, field, "missing 'id'");
    a.id = r_.identifier(n["id"], field + ".id");
    if (!n["kind"]) r_.fail(n, field, "missing 'kind' (human or robot)");
    const std::string kind = r_.str(n["kind"], field + ".kind");
    if (kind == "human") a.kind = EntityKind::Human;
    else if (kind == "robot") a.kind = EntityKind::Robot;
    else r_.fail(n["kind"], field + ".kind", "expected 'human' or 'robot', got '" + kind + "'");
    if (!n["pose"]) r_.fail(n, field, "missing 'pose'");
    a.pose = r_.pose(n["pose"], field + ".pose");

    const bool human = a.kind == EntityKind::Human;
    for (const char* key : {"height", "posture"})
      if (n[key] && !human) r_.fail(n[key], field + "." + key, "only a human has a " + std::string(key));
    for (const char* key : {"urdf", "joints", "camera", "end_effectors"})
      if (n[key] && human) r_.fail(n[key], field + "." + key, "only a robot has " + std::string(key));

    if (n["height"]) a.state.height = r_.number(n["height"], field + ".height");
    if (n["posture"]) {
      const std::string p = r_.str(n["posture"], field + ".posture");
      if (const std::string problem = sdk::readPosture(p, a.state.posture); !problem.empty())
        r_.fail(n["posture"], field + ".posture", problem);
    }
    if (n["gaze"]) {
      a.state.gaze_target = gaze(n["gaze"], field + ".gaze");
      a.state.gaze_entity = targetEntity(n["gaze"], field + ".gaze");
    }
    if (n["pointing"]) a.state.pointing = pointing(n["pointing"], field + ".pointing", a.kind);
    if (n["urdf"]) a.urdf = resolve(r_.str(n["urdf"], field + ".urdf"));
    if (n["joints"]) a.joints = joints(n["joints"], field + ".joints");
    if (const YAML::Node cam = n["camera"]) {
      r_.checkKeys(cam, field + ".camera", {"link", "pose", "fov", "foa"});
      CameraSpec c;
      if (cam["link"]) c.link = r_.str(cam["link"], field + ".camera.link");
      if (cam["pose"]) c.offset = r_.pose(cam["pose"], field + ".camera.pose");
      auto angles = [&](const char* key, double& h, double& v) {
        const YAML::Node f = cam[key];
        if (!f) return;
        const std::string fld = field + ".camera." + key;
        if (!f.IsSequence() || f.size() != 2) r_.fail(f, fld, "expected [horizontal, vertical] in degrees");
        h = r_.number(f[0], fld + "[0]");
        v = r_.number(f[1], fld + "[1]");
      };
      angles("fov", c.fov_h, c.fov_v);
      angles("foa", c.foa_h, c.foa_v);
      if (!cam["foa"]) c.narrowAttention();
      a.camera = c;
    }
    if (const YAML::Node ee = n["end_effectors"]) {
      r_.expectSequence(ee, field + ".end_effectors");
      for (const auto& e : ee) a.end_effectors.push_back(r_.str(e, field + ".end_effectors"));
    }
    kinds_[a.id] = a.kind;
    return a;
  }

  ScenarioStep step(const YAML::Node& n, const std::string& field, std::size_t index) {
    r_.checkKeys(n, field, {"at", "label", "move", "agents", "remove", "add", "query", "inform"});
    ScenarioStep s;
    s.where = r_.where(n);
    noteLines(n, field, s.lines);
    if (!n["at"]) r_.fail(n, field, "missing 'at' (the step's time in seconds)");
    s.at = r_.number(n["at"], field + ".at");
    // Unlabelled, a step is labelled by its number from 1: the number `--at` takes.
    s.label = n["label"] ? r_.str(n["label"], field + ".label") : std::to_string(index + 1);

    if (const YAML::Node remove = n["remove"]) {
      r_.expectSequence(remove, field + ".remove");
      for (std::size_t i = 0; i < remove.size(); ++i) {
        const std::string f = field + ".remove[" + std::to_string(i) + "]";
        const EntityId e = r_.identifier(remove[i], f);
        agents_.erase(e);
        objects_.erase(e);
        s.perception.remove.push_back({e, f});
      }
    }
    if (const YAML::Node add = n["add"]) {
      r_.expectSequence(add, field + ".add");
      for (std::size_t i = 0; i < add.size(); ++i) {
        const std::string f = field + ".add[" + std::to_string(i) + "]";
        if (add[i].IsMap() && add[i]["kind"]) {
          s.perception.add_agents.push_back({agent(add[i], f), f});
          declare(s.perception.add_agents.back().value.id, true);
        } else {
          s.perception.add_objects.push_back({object(add[i], f), f});
          declare(s.perception.add_objects.back().value.id, false);
        }
      }
    }
    if (const YAML::Node move = n["move"]) {
      r_.expectMap(move, field + ".move");
      for (const auto& kv : move) {
        const EntityId id = r_.identifier(kv.first, field + ".move");
        s.perception.moves.push_back({{id, r_.pose(kv.second, field + ".move." + id)}, field + ".move." + id});
      }
    }
    if (const YAML::Node agents = n["agents"]) {
      r_.expectMap(agents, field + ".agents");
      for (const auto& kv : agents) {
        const EntityId id = r_.identifier(kv.first, field + ".agents");
        const std::string f = field + ".agents." + id;
        r_.checkKeys(kv.second, f, {"gaze", "pointing", "joints", "posture"});
        AgentUpdate u;
        u.id = id;
        if (kv.second["gaze"]) {
          u.gaze_set = true;
          u.gaze = gaze(kv.second["gaze"], f + ".gaze");
          u.gaze_entity = targetEntity(kv.second["gaze"], f + ".gaze");
        }
        if (kv.second["pointing"]) {
          u.pointing_set = true;
          u.pointing = pointing(kv.second["pointing"], f + ".pointing", kindOf(id));
        }
        if (const YAML::Node j = kv.second["joints"]) u.joints = joints(j, f + ".joints");
        if (const YAML::Node posture = kv.second["posture"]) {
          const std::string p = r_.str(posture, f + ".posture");
          sdk::Posture read = sdk::Posture::Standing;
          if (const std::string problem = sdk::readPosture(p, read); !problem.empty()) r_.fail(posture, f + ".posture", problem);
          u.posture = read;
        }
        s.perception.agents.push_back({std::move(u), f});
      }
    }
    if (const YAML::Node inform = n["inform"]) {
      r_.expectMap(inform, field + ".inform");
      for (const auto& kv : inform) {
        const EntityId agent = r_.identifier(kv.first, field + ".inform");
        if (!agents_.count(agent)) r_.fail(kv.first, field + ".inform", "'" + agent + "' is not an agent in the scene");
        const std::string f = field + ".inform." + agent;
        r_.expectSequence(kv.second, f);
        std::vector<EntityId> objects;
        for (const auto& item : kv.second) {
          const EntityId id = r_.identifier(item, f);
          expectKnown(item, f, id);
          if (agents_.count(id)) r_.fail(item, f, "'" + id + "' is an agent: agents know where agents are; inform names objects");
          objects.push_back(id);
        }
        s.informs.emplace_back(agent, std::move(objects));
      }
    }
    if (const YAML::Node query = n["query"]) {
      r_.expectSequence(query, field + ".query");
      for (std::size_t i = 0; i < query.size(); ++i) {
        const std::string f = field + ".query[" + std::to_string(i) + "]";
        const YAML::Node q = query[i];
        r_.checkKeys(q, f, {"relation", "agent", "object"});
        for (const char* key : {"relation", "agent", "object"})
          if (!q[key]) r_.fail(q, f, std::string("missing '") + key + "'");
        QuerySpec spec{r_.identifier(q["relation"], f + ".relation"), r_.identifier(q["agent"], f + ".agent"),
                       r_.identifier(q["object"], f + ".object"), r_.where(q)};
        if (!agents_.count(spec.agent)) r_.fail(q["agent"], f + ".agent", "'" + spec.agent + "' is not an agent in the scene");
        expectKnown(q["object"], f + ".object", spec.object);
        s.queries.push_back(std::move(spec));
      }
    }
    return s;
  }

  EntityKind kindOf(const EntityId& id) const {
    auto it = kinds_.find(id);
    return it == kinds_.end() ? EntityKind::Human : it->second;
  }

  YamlReader r_;
  std::string dir_;
  std::set<EntityId> agents_, objects_;
  std::map<EntityId, EntityKind> kinds_;
  MeshLimits mesh_limits_;  // the deployment's, once it is read
};

// A recording's text as YAML; a syntax error names its line.
YAML::Node loadRecorded(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(source, e.mark.line + 1, "malformed record: " + e.msg);
  }
}

}  // namespace

namespace core {

std::vector<ScenarioStep> readRecordedSteps(const std::vector<std::string>& steps, const std::string& source,
                                            const MeshLimits& limits) {
  if (steps.empty()) return {};
  // One step per line, as in the scenario `vantage journal export-scenario` writes.
  std::string text;
  for (const auto& s : steps) text += "- " + s + "\n";
  try {
    return ScenarioParser(source, limits).parseSteps(loadRecorded(text, source));
  } catch (const YAML::Exception& e) {
    throw InputError(source, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
}

Pose readRecordedPose(const std::string& text, const std::string& source) {
  try {
    return YamlReader(source).pose(loadRecorded(text, source), "pose");
  } catch (const YAML::Exception& e) {
    throw InputError(source, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
}

Shape readRecordedShape(const std::string& text, const std::string& source, const MeshLimits& limits) {
  try {
    return ScenarioParser(source, limits).parseShape(loadRecorded(text, source));
  } catch (const YAML::Exception& e) {
    throw InputError(source, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
}

}  // namespace core

int FieldLines::lineOf(std::string field) const {
  while (!field.empty()) {
    if (auto it = lines.find(field); it != lines.end()) return it->second;
    const std::size_t cut = field.find_last_of(".[");
    if (cut == std::string::npos) break;
    field.resize(cut);
  }
  return 0;
}

InputError FieldLines::place(const std::string& file, const std::string& field, const std::string& what) const {
  return InputError(file, lineOf(field), field.empty() ? what : field + ": " + what);
}

void FieldLines::rethrowPlaced(const std::string& file) const {
  try {
    throw;
  } catch (const UsageError& e) {
    throw place(file, e.field(), e.message());
  } catch (const InputError& e) {
    if (e.field().empty()) throw;
    throw place(file, e.field(), e.what());  // a mesh or URDF file named by a field
  }
}

PerceptionUpdate Scenario::initialScene() const {
  PerceptionUpdate u;
  for (std::size_t i = 0; i < agents.size(); ++i) u.add_agents.push_back({agents[i], "agents[" + std::to_string(i) + "]"});
  for (std::size_t i = 0; i < objects.size(); ++i) u.add_objects.push_back({objects[i], "objects[" + std::to_string(i) + "]"});
  return u;
}

namespace {

// Admits @p update to @p scene and applies it, as Engine::apply() does; an error is placed
// on the line of its field.
void admitPlaced(core::Scene& scene, const PerceptionUpdate& update, const FieldLines& lines, const std::string& file,
                 const MeshLimits& limits) {
  try {
    core::admit(scene, update, limits).applyTo(scene);
  } catch (...) {
    lines.rethrowPlaced(file);
  }
}

}  // namespace

Scenario loadScenario(const std::string& path) {
  if (const auto why = YamlReader::fileProblem(path, "scenario file"); !why.empty()) throw InputError(path, 0, why);
  Scenario scenario;
  try {
    scenario = ScenarioParser(path).parse();
  } catch (const YAML::Exception& e) {
    // Anything yaml-cpp itself rejects past parsing (a malformed key, for instance).
    throw InputError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
  // What the perception means, checked by the admission every update gets, step after step
  // on a scene of its own: the errors a run would meet, before any plugin is loaded.
  core::Scene scene;
  const MeshLimits limits = scenario.deployment.meshLimits();
  admitPlaced(scene, scenario.initialScene(), scenario.lines, scenario.file, limits);
  for (const auto& step : scenario.steps) admitPlaced(scene, step.perception, step.lines, scenario.file, limits);
  return scenario;
}

}  // namespace vantage

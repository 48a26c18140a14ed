#include "protocol.hpp"

#include "vantage/bounds.hpp"

#include <cmath>
#include <filesystem>
#include <set>
#include <vector>

namespace vantage::serve {
namespace {

const char* typeName(Json::value_t t) {
  switch (t) {
    case Json::value_t::object: return "an object";
    case Json::value_t::array: return "an array";
    case Json::value_t::string: return "a string";
    case Json::value_t::boolean: return "a boolean";
    case Json::value_t::number_float:
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned: return "a number";
    case Json::value_t::null: return "null";
    default: return "a value";
  }
}

bool hasType(const Json& v, Json::value_t t) {
  if (t == Json::value_t::number_float) return v.is_number();
  return v.type() == t;
}

std::string join(const std::string& field, const std::string& key) { return field.empty() ? key : field + "." + key; }
std::string index(const std::string& field, std::size_t i) { return field + "[" + std::to_string(i) + "]"; }

Vec3 parseVector(const Json& v, const std::string& field) {
  if (v.is_array()) {
    if (v.size() != 3) throw UpdateError(field, "expected [x, y, z], got " + std::to_string(v.size()) + " numbers");
    return {finiteNumber(v[0], index(field, 0)), finiteNumber(v[1], index(field, 1)), finiteNumber(v[2], index(field, 2))};
  }
  if (v.is_object()) {
    return {finiteNumber(member(v, "x", field, Json::value_t::number_float), join(field, "x")),
            finiteNumber(member(v, "y", field, Json::value_t::number_float), join(field, "y")),
            finiteNumber(member(v, "z", field, Json::value_t::number_float), join(field, "z"))};
  }
  throw UpdateError(field, std::string("expected a point ([x, y, z] or {x, y, z}), got ") + typeName(v.type()));
}

double stampSeconds(const Json& stamp, const std::string& field) {
  if (stamp.is_number()) return finiteNumber(stamp, field);
  if (!stamp.is_object()) throw UpdateError(field, "expected {sec, nanosec}");
  // ROS 2 (builtin_interfaces/Time) and ROS 1 (secs, nsecs) spellings.
  const char* sec_key = stamp.contains("sec") ? "sec" : "secs";
  const char* nsec_key = stamp.contains("nanosec") ? "nanosec" : (stamp.contains("nsec") ? "nsec" : "nsecs");
  const double sec = stamp.contains(sec_key) ? finiteNumber(stamp[sec_key], join(field, sec_key)) : 0.0;
  const double nsec = stamp.contains(nsec_key) ? finiteNumber(stamp[nsec_key], join(field, nsec_key)) : 0.0;
  if (sec < 0 || nsec < 0 || nsec >= 1e9) throw UpdateError(field, "sec must be >= 0 and nanosec in [0, 1e9)");
  return sec + nsec * 1e-9;
}

Shape parseShape(const Json& v, const std::string& field, const std::string& base_dir) {
  if (!v.is_object() || v.size() == 0)
    throw UpdateError(field, "expected one of {box: [x, y, z]}, {cylinder: [radius, height]}, {sphere: r}, {mesh: ...}");
  for (const auto& [key, value] : v.items())
    if (key != "box" && key != "cylinder" && key != "sphere" && key != "mesh" && key != "scale")
      throw UpdateError(join(field, key), "unknown field of a shape (it has: box, cylinder, sphere, mesh, scale)");
  const int kinds = int(v.contains("box")) + int(v.contains("cylinder")) + int(v.contains("sphere")) + int(v.contains("mesh"));
  if (kinds != 1) throw UpdateError(field, "give exactly one of box, cylinder, sphere or mesh");
  if (v.contains("scale") && !v.contains("mesh")) throw UpdateError(join(field, "scale"), "only a mesh takes a scale");
  auto positive = [&](const Json& n, const std::string& f) {
    const double d = finiteNumber(n, f);
    if (const std::string problem = bounds::size(d); !problem.empty()) throw UpdateError(f, problem);
    return d;
  };
  if (v.contains("box")) {
    const Json& b = v["box"];
    if (!b.is_array() || b.size() != 3) throw UpdateError(join(field, "box"), "expected [x, y, z] in metres");
    return sdk::BoxShape{{positive(b[0], join(field, "box[0]")), positive(b[1], join(field, "box[1]")),
                          positive(b[2], join(field, "box[2]"))}};
  }
  if (v.contains("cylinder")) {
    const Json& c = v["cylinder"];
    if (!c.is_array() || c.size() != 2) throw UpdateError(join(field, "cylinder"), "expected [radius, height] in metres");
    return sdk::CylinderShape{positive(c[0], join(field, "cylinder[0]")), positive(c[1], join(field, "cylinder[1]"))};
  }
  if (v.contains("sphere")) return sdk::SphereShape{positive(v["sphere"], join(field, "sphere"))};
  if (v.contains("mesh")) {
    const Json& m = v["mesh"];
    const std::string f = join(field, "mesh");
    sdk::MeshShape mesh;
    if (v.contains("scale")) mesh.scale = positive(v["scale"], join(field, "scale"));
    if (m.is_string()) {  // a file on the server's side
      if (const std::string problem = bounds::path(m.get<std::string>()); !problem.empty())
        throw UpdateError(f, "the path " + problem);
      std::filesystem::path p(m.get<std::string>());
      if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
      mesh.path = p.lexically_normal().string();
      return mesh;
    }
    if (!m.is_object()) throw UpdateError(f, "expected a file path or {vertices: [[x, y, z]...], triangles: [[i, j, k]...]}");
    const Json& vertices = member(m, "vertices", f, Json::value_t::array);
    const Json& triangles = member(m, "triangles", f, Json::value_t::array);
    if (vertices.empty() || triangles.empty()) throw UpdateError(f, "a mesh needs vertices and triangles");
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      mesh.vertices.push_back(mesh.scale * parseVector(vertices[i], index(join(f, "vertices"), i)));
      if (mesh.vertices.back().cwiseAbs().maxCoeff() > bounds::kMaxSize)
        throw UpdateError(index(join(f, "vertices"), i), "a vertex lies within +-" + std::to_string(int(bounds::kMaxSize)) +
                                                             " m of its entity (after scale)");
    }
    for (std::size_t i = 0; i < triangles.size(); ++i) {
      const Json& t = triangles[i];
      const std::string tf = index(join(f, "triangles"), i);
      if (!t.is_array() || t.size() != 3) throw UpdateError(tf, "expected [i, j, k]");
      std::array<std::uint32_t, 3> tri{};
      for (int k = 0; k < 3; ++k) {
        if (!t[k].is_number_unsigned() || t[k].get<std::uint64_t>() >= mesh.vertices.size())
          throw UpdateError(index(tf, k), "expected a vertex index below " + std::to_string(mesh.vertices.size()));
        tri[k] = t[k].get<std::uint32_t>();
      }
      mesh.triangles.push_back(tri);
    }
    mesh.path = "inline";
    return mesh;
  }
  throw UpdateError(field, "unknown shape (expected box, cylinder, sphere or mesh)");
}

std::optional<sdk::Pointing> parsePointing(const Json& v, const std::string& field) {
  if (v.is_null()) return std::nullopt;
  if (!v.is_object()) throw UpdateError(field, "expected {hand, target: [x, y, z]} or null");
  sdk::Pointing p;
  p.hand = optionalString(v, "hand", field).value_or("right");
  if (v.contains("target") && v["target"].is_string()) p.target_entity = v["target"].get<std::string>();  // followed
  else p.target = parseVector(member(v, "target", field, Json::value_t::array), join(field, "target"));
  return p;
}

std::optional<Vec3> parseGaze(const Json& v, const std::string& field) {
  if (v.is_null()) return std::nullopt;
  if (!v.is_object()) throw UpdateError(field, "expected {target: [x, y, z] or an entity id} or null");
  if (!v.contains("target")) throw UpdateError(join(field, "target"), "missing");
  if (v["target"].is_string()) return std::nullopt;  // an entity: see gazeEntity
  return parseVector(v["target"], join(field, "target"));
}

// A gaze target named by entity (`{"target": "MUG"}`), followed as it moves; "" otherwise.
std::string gazeEntity(const Json& v) {
  return v.is_object() && v.contains("target") && v["target"].is_string() ? v["target"].get<std::string>() : "";
}

std::map<std::string, double> parseJoints(const Json& v, const std::string& field) {
  if (!v.is_object()) throw UpdateError(field, "expected {joint: value, ...} (degrees, or metres for prismatic joints)");
  std::map<std::string, double> out;
  for (const auto& [name, value] : v.items()) out[name] = finiteNumber(value, join(field, name));
  return out;
}

// The poses a frame_id may name while an update is read: the engine's scene, with what the
// update has removed, added and moved so far.
struct KnownPoses {
  const Engine& engine;
  std::map<EntityId, Pose> changed;
  std::set<EntityId> removed;
  std::optional<Pose> find(const EntityId& id) const {
    if (auto it = changed.find(id); it != changed.end()) return it->second;
    if (removed.count(id)) return std::nullopt;
    return engine.poseOf(id);
  }
  void set(const EntityId& id, const Pose& pose) { changed[id] = pose; }
  void erase(const EntityId& id) {
    changed.erase(id);
    removed.insert(id);
  }
};

// A pose given as a TransformStamped-like object: `transform` with an optional `header`
// whose frame may be the world or an entity.
Pose parseStampedPose(const Json& v, const std::string& field, const FrameConvention& frames,
                      const KnownPoses& known, std::optional<double>& stamp) {
  Pose base = Pose::Identity();
  if (v.contains("header")) {
    const Json& header = v["header"];
    const std::string hf = join(field, "header");
    if (!header.is_object()) throw UpdateError(hf, "expected {stamp, frame_id}");
    if (header.contains("stamp")) {
      const double s = stampSeconds(header["stamp"], join(hf, "stamp"));
      if (s > 0) stamp = std::max(stamp.value_or(0.0), s);
    }
    const std::string frame = optionalString(header, "frame_id", hf).value_or("");
    if (!frame.empty() && frame != frames.world) {
      const std::optional<Pose> frame_pose = known.find(frame);
      if (!frame_pose)
        throw UpdateError(join(hf, "frame_id"), "unknown frame '" + frame + "' (the world frame is '" + frames.world +
                                                    "'; an entity's id gives a pose relative to it)");
      base = *frame_pose;
    }
  }
  return base * parseTransform(member(v, "transform", field, Json::value_t::object), join(field, "transform"), frames);
}

}  // namespace

Json parseMessage(const std::string& text) {
  // The keys seen in each open object, and the path to it, for the error's field.
  struct Open {
    std::set<std::string> keys;
    std::string path;
    bool object = false;
    std::size_t items = 0;
  };
  std::vector<Open> open;
  std::string last_key;
  auto child = [&]() {
    if (open.empty()) return std::string();
    const Open& o = open.back();
    return o.object ? join(o.path, last_key) : index(o.path, o.items - 1);
  };
  auto note_value = [&]() {
    if (!open.empty() && !open.back().object) ++open.back().items;
  };
  const Json::parser_callback_t check = [&](int depth, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
      case Json::parse_event_t::array_start: {
        if (depth >= kMaxJsonDepth)
          throw UpdateError(child(), "the message nests deeper than " + std::to_string(kMaxJsonDepth) + " levels");
        note_value();
        const std::string path = child();
        open.push_back({{}, path, event == Json::parse_event_t::object_start, 0});
        break;
      }
      case Json::parse_event_t::key: {
        const std::string key = parsed.get<std::string>();
        if (!open.empty() && !open.back().keys.insert(key).second)
          throw UpdateError(join(open.back().path, key), "the key '" + key + "' is given twice in one object");
        last_key = key;
        break;
      }
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!open.empty()) open.pop_back();
        break;
      case Json::parse_event_t::value: note_value(); break;
    }
    return true;
  };
  try {
    return Json::parse(text, check);
  } catch (const Json::parse_error& e) {
    throw std::invalid_argument(std::string("malformed JSON: ") + e.what());
  } catch (const Json::out_of_range& e) {
    // A number literal beyond a double (2e308) is a parse failure, not a value.
    throw std::invalid_argument(std::string("malformed JSON: ") + e.what());
  }
}

const Json& member(const Json& object, const std::string& key, const std::string& field, Json::value_t type) {
  if (!object.is_object()) throw UpdateError(field, "expected an object");
  auto it = object.find(key);
  if (it == object.end()) throw UpdateError(join(field, key), "missing");
  if (!hasType(*it, type))
    throw UpdateError(join(field, key), std::string("expected ") + typeName(type) + ", got " + typeName(it->type()));
  return *it;
}

double finiteNumber(const Json& value, const std::string& field) {
  if (!value.is_number()) throw UpdateError(field, std::string("expected a number, got ") + typeName(value.type()));
  const double d = value.get<double>();
  if (!std::isfinite(d)) throw UpdateError(field, "not a finite number");
  return d;
}

std::optional<std::string> optionalString(const Json& object, const std::string& key, const std::string& field) {
  auto it = object.find(key);
  if (it == object.end() || it->is_null()) return std::nullopt;
  if (!it->is_string()) throw UpdateError(join(field, key), std::string("expected a string, got ") + typeName(it->type()));
  return it->get<std::string>();
}

Pose parseTransform(const Json& t, const std::string& field, const FrameConvention& frames) {
  const Json& tr = member(t, "translation", field, Json::value_t::object);
  const Vec3 xyz = parseVector(tr, join(field, "translation"));
  if ((xyz.array().abs() > frames.scene_bound).any()) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "outside the scene's bounds (+-%g m on each axis)", frames.scene_bound);
    throw UpdateError(join(field, "translation"), buf);
  }
  Pose pose = Pose::Identity();
  pose.translation() = xyz;
  if (t.contains("rotation")) {
    const std::string rf = join(field, "rotation");
    const Json& r = member(t, "rotation", field, Json::value_t::object);
    const double x = finiteNumber(member(r, "x", rf, Json::value_t::number_float), join(rf, "x"));
    const double y = finiteNumber(member(r, "y", rf, Json::value_t::number_float), join(rf, "y"));
    const double z = finiteNumber(member(r, "z", rf, Json::value_t::number_float), join(rf, "z"));
    const double w = finiteNumber(member(r, "w", rf, Json::value_t::number_float), join(rf, "w"));
    Eigen::Quaterniond q(w, x, y, z);
    const double n = q.norm();
    if (std::abs(n - 1.0) > frames.quaternion_tolerance) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "the quaternion's norm is %.6g, not 1 (within %g it is normalized)", n,
                    frames.quaternion_tolerance);
      throw UpdateError(rf, buf);
    }
    pose.linear() = q.normalized().toRotationMatrix();
  }
  return pose;
}

Json transformJson(const Pose& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Vec3 t = pose.translation();
  return Json{{"translation", {{"x", t.x()}, {"y", t.y()}, {"z", t.z()}}},
              {"rotation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}

ParsedUpdate parseUpdate(const Json& msg, const Engine& engine, const FrameConvention& frames,
                         const std::string& base_dir) {
  ParsedUpdate out;
  static const std::set<std::string> kKeys{"op", "id", "time", "source", "tag", "remove", "add", "transforms", "agents"};
  for (const auto& [key, value] : msg.items())
    if (!kKeys.count(key)) throw UpdateError(key, "unknown field of an update (it has: time, source, tag, remove, add, transforms, agents)");
  if (msg.contains("time")) {
    out.time = finiteNumber(msg["time"], "time");
    if (*out.time < 0) throw UpdateError("time", "scene time must not be negative");
  }
  out.tag = optionalString(msg, "tag", "").value_or("");
  // Poses of the entities a frame_id may name: the scene's (looked up, not copied), less
  // those this update removes, with those it adds and moves.
  KnownPoses known{engine, {}, {}};
  if (msg.contains("remove")) {
    const Json& r = msg["remove"];
    if (!r.is_array()) throw UpdateError("remove", "expected an array of entity ids");
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (!r[i].is_string()) throw UpdateError(index("remove", i), "expected an entity id");
      out.update.remove.push_back({r[i].get<std::string>(), index("remove", i)});
      known.erase(r[i].get<std::string>());
    }
  }
  if (msg.contains("add")) {
    const Json& adds = msg["add"];
    if (!adds.is_array()) throw UpdateError("add", "expected an array of entities");
    for (std::size_t i = 0; i < adds.size(); ++i) {
      const Json& a = adds[i];
      const std::string f = index("add", i);
      if (!a.is_object()) throw UpdateError(f, "expected an entity");
      std::string id = optionalString(a, "id", f).value_or(optionalString(a, "child_frame_id", f).value_or(""));
      if (id.empty()) throw UpdateError(join(f, "id"), "missing (or give child_frame_id)");
      const std::string kind = optionalString(a, "kind", f).value_or("object");
      Pose pose = Pose::Identity();
      if (a.contains("transform")) pose = parseStampedPose(a, f, frames, known, out.stamp);
      if (kind == "object") {
        ObjectSpec o;
        o.id = id;
        o.pose = pose;
        o.shape = parseShape(member(a, "shape", f, Json::value_t::object), join(f, "shape"), base_dir);
        if (a.contains("movable")) o.movable = member(a, "movable", f, Json::value_t::boolean).get<bool>();
        if (a.contains("color")) o.color = parseVector(a["color"], join(f, "color"));
        out.update.add_objects.push_back({std::move(o), f});
      } else if (kind == "human" || kind == "robot") {
        AgentSpec s;
        s.id = id;
        s.kind = kind == "human" ? EntityKind::Human : EntityKind::Robot;
        s.pose = pose;
        if (a.contains("height")) s.state.height = finiteNumber(a["height"], join(f, "height"));
        if (auto posture = optionalString(a, "posture", f)) {
          if (const std::string problem = sdk::readPosture(*posture, s.state.posture); !problem.empty())
            throw UpdateError(join(f, "posture"), problem);
        }
        if (a.contains("gaze")) {
          s.state.gaze_target = parseGaze(a["gaze"], join(f, "gaze"));
          s.state.gaze_entity = gazeEntity(a["gaze"]);
        }
        if (a.contains("pointing")) s.state.pointing = parsePointing(a["pointing"], join(f, "pointing"));
        if (auto urdf = optionalString(a, "urdf", f)) {
          std::filesystem::path p(*urdf);
          if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
          s.urdf = p.lexically_normal().string();
        }
        if (a.contains("joints")) s.joints = parseJoints(a["joints"], join(f, "joints"));
        if (a.contains("end_effectors")) {
          const Json& ee = member(a, "end_effectors", f, Json::value_t::array);
          for (std::size_t k = 0; k < ee.size(); ++k) {
            if (!ee[k].is_string()) throw UpdateError(index(join(f, "end_effectors"), k), "expected a link name");
            s.end_effectors.push_back(ee[k].get<std::string>());
          }
        }
        if (a.contains("camera")) {
          const Json& c = member(a, "camera", f, Json::value_t::object);
          const std::string cf = join(f, "camera");
          CameraSpec cam;
          cam.link = optionalString(c, "link", cf).value_or("");
          if (c.contains("transform")) cam.offset = parseTransform(member(c, "transform", cf, Json::value_t::object), join(cf, "transform"), frames);
          auto angles = [&](const char* key, double& h, double& v) {
            if (!c.contains(key)) return;
            const Json& fov = c[key];
            const std::string ff = join(cf, key);
            if (!fov.is_array() || fov.size() != 2) throw UpdateError(ff, "expected [horizontal, vertical] degrees");
            h = finiteNumber(fov[0], index(ff, 0));
            v = finiteNumber(fov[1], index(ff, 1));
          };
          angles("fov", cam.fov_h, cam.fov_v);
          angles("foa", cam.foa_h, cam.foa_v);
          if (!c.contains("foa")) cam.narrowAttention();
          s.camera = cam;
        }
        out.update.add_agents.push_back({std::move(s), f});
      } else {
        throw UpdateError(join(f, "kind"), "expected object, human or robot, got '" + kind + "'");
      }
      known.set(id, pose);
    }
  }
  if (msg.contains("transforms")) {
    const Json& ts = msg["transforms"];
    if (!ts.is_array()) throw UpdateError("transforms", "expected an array of geometry_msgs/TransformStamped");
    for (std::size_t i = 0; i < ts.size(); ++i) {
      const std::string f = index("transforms", i);
      const Json& t = ts[i];
      if (!t.is_object()) throw UpdateError(f, "expected a geometry_msgs/TransformStamped");
      const std::string& id = member(t, "child_frame_id", f, Json::value_t::string).get_ref<const std::string&>();
      const Pose pose = parseStampedPose(t, f, frames, known, out.stamp);
      out.update.moves.push_back({{id, pose}, join(f, "child_frame_id")});
      if (known.find(id)) known.set(id, pose);
    }
  }
  if (msg.contains("agents")) {
    const Json& agents = msg["agents"];
    if (!agents.is_object()) throw UpdateError("agents", "expected {AGENT: {gaze, pointing, joints, posture}, ...}");
    for (const auto& [id, a] : agents.items()) {
      const std::string f = join("agents", id);
      if (!a.is_object()) throw UpdateError(f, "expected {gaze, pointing, joints}");
      AgentUpdate u;
      u.id = id;
      for (const auto& [key, value] : a.items()) {
        if (key == "gaze") {
          u.gaze_set = true;
          u.gaze = parseGaze(value, join(f, key));
          u.gaze_entity = gazeEntity(value);
        } else if (key == "pointing") {
          u.pointing_set = true;
          u.pointing = parsePointing(value, join(f, key));
        } else if (key == "joints") {
          u.joints = parseJoints(value, join(f, key));
        } else if (key == "posture") {
          sdk::Posture read = sdk::Posture::Standing;
          const std::string problem =
              value.is_string() ? sdk::readPosture(value.get<std::string>(), read) : "expected 'standing' or 'sitting', got " + value.dump();
          if (!problem.empty()) throw UpdateError(join(f, key), problem);
          u.posture = read;
        } else {
          throw UpdateError(join(f, key), "unknown field of an agent update (it has: gaze, pointing, joints, posture)");
        }
      }
      out.update.agents.push_back({std::move(u), f});
    }
  }
  return out;
}

}  // namespace vantage::serve

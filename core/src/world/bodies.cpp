#include "world/bodies.hpp"

#include <algorithm>

#include <sstream>

#include <iomanip>

#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>

#include "world/mesh_loader.hpp"
#include "world/urdf_check.hpp"
#include "world/scene.hpp"
#include "vantage/error.hpp"

namespace vantage::core {
namespace {

Pose translation(const Vec3& t) {
  Pose p = Pose::Identity();
  p.translation() = t;
  return p;
}

// A frame at @p origin whose x axis points along @p direction, z as close to world up as can be.
Pose lookingAlong(const Vec3& origin, Vec3 direction) {
  Pose p = Pose::Identity();
  p.translation() = origin;
  if (direction.norm() < 1e-9) return p;
  direction.normalize();
  Vec3 left = Vec3::UnitZ().cross(direction);
  if (left.norm() < 1e-6) left = Vec3::UnitY();
  left.normalize();
  const Vec3 up = direction.cross(left);
  p.linear().col(0) = direction;
  p.linear().col(1) = left;
  p.linear().col(2) = up;
  return p;
}

// A cylinder (along its z axis) from @p a to @p b.
BodyPart limb(const std::string& name, const Vec3& a, const Vec3& b, double radius) {
  Pose p = lookingAlong(0.5 * (a + b), b - a);
  // lookingAlong puts the direction on x; the cylinder's axis is z: rotate x onto z.
  p.linear() = p.linear() * Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()).toRotationMatrix();
  return {name, std::make_shared<const Shape>(sdk::CylinderShape{radius, (b - a).norm()}), p, {}};
}

void grow(sdk::Aabb& box, bool& empty, const sdk::Aabb& other) {
  if (empty) {
    box = other;
    empty = false;
    return;
  }
  box.min = box.min.cwiseMin(other.min);
  box.max = box.max.cwiseMax(other.max);
}

// The world box of a part from its local box's corners: exact for boxes, a slightly larger
// box for meshes, without touching their vertices at every update.
sdk::Aabb partBox(const BodyPart& part) {
  if (!std::holds_alternative<sdk::MeshShape>(*part.shape)) return worldBox(*part.shape, part.local_box, part.pose);
  const Vec3 centre = part.pose * part.local_box.center();
  const Vec3 half = part.pose.linear().cwiseAbs() * (0.5 * part.local_box.size());
  return {centre - half, centre + half};
}

void finish(AgentBody& body) {
  bool empty = true;
  for (auto& part : body.parts) {
    if (part.local_box.size().isZero() && !std::holds_alternative<sdk::NoShape>(*part.shape))
      part.local_box = localBox(*part.shape);
    grow(body.box, empty, partBox(part));
  }
  for (auto& part : body.collision_parts)
    if (part.local_box.size().isZero()) part.local_box = localBox(*part.shape);
  const Vec3 eye = body.eyes.pose.translation();
  grow(body.box, empty, {eye, eye});
  if (body.pointing) grow(body.box, empty, {body.pointing->pose.translation(), body.pointing->pose.translation()});
}

Pose urdfPose(const urdf::Pose& p) {
  Pose out = Pose::Identity();
  out.translation() = Vec3(p.position.x, p.position.y, p.position.z);
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  out.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  return out;
}

}  // namespace

HumanProportions::HumanProportions(const sdk::AgentState& state)
    : height(state.height), sitting(state.posture == sdk::Posture::Sitting) {
  const double h = height;
  hip = 0.530 * h;
  shoulder = 0.818 * h;
  head_centre = 0.926 * h;
  head_radius = 0.065 * h;
  thigh = 0.245 * h;
  upper_arm = 0.186 * h;
  forearm = 0.146 * h;
  hand = 0.108 * h;
  half_shoulders = 0.129 * h;
  half_hips = 0.05 * h;
  // Sitting: the pelvis on a seat at knee height above the pose, thighs forward, feet under
  // the knees.
  seat = sitting ? 0.285 * h : hip;
  lift = seat - hip;
  knee_x = sitting ? thigh : 0.0;
}

AgentBody humanBody(const Pose& base, const sdk::AgentState& state) {
  const HumanProportions sizes(state);
  const double h = sizes.height;
  const bool sitting = sizes.sitting;
  const double hip = sizes.hip, shoulder = sizes.shoulder, head_centre = sizes.head_centre, thigh = sizes.thigh;
  const double upper_arm = sizes.upper_arm, forearm = sizes.forearm, hand = sizes.hand;
  const double half_shoulders = sizes.half_shoulders, half_hips = sizes.half_hips;
  const double seat = sizes.seat, lift = sizes.lift, knee_x = sizes.knee_x;

  AgentBody body;
  auto local = [&](const Vec3& v) -> Vec3 { return base * v; };
  auto part = [&](const std::string& name, Shape shape, const Vec3& centre) {
    Pose p = base;
    p.translation() = base * centre;
    body.parts.push_back({name, std::make_shared<const Shape>(std::move(shape)), p, {}});
  };

  const double head_r = sizes.head_radius;
  const Vec3 head(0, 0, head_centre + lift);
  part("head", sdk::SphereShape{head_r}, head);
  part("torso", sdk::BoxShape{Vec3(0.11 * h, 0.2 * h, shoulder - hip)}, Vec3(0, 0, 0.5 * (hip + shoulder) + lift));
  for (const int side : {1, -1}) {
    const std::string s = side > 0 ? "l_" : "r_";
    const Vec3 hip_joint(0, side * half_hips, seat);
    const Vec3 knee = sitting ? Vec3(knee_x, side * half_hips, seat) : Vec3(0, side * half_hips, hip - thigh);
    const Vec3 ankle(knee_x, side * half_hips, 0.04 * h);
    body.parts.push_back(limb(s + "thigh", local(hip_joint), local(knee), 0.045 * h));
    body.parts.push_back(limb(s + "shin", local(knee), local(ankle), 0.03 * h));
    part(s + "foot", sdk::BoxShape{Vec3(0.152 * h, 0.055 * h, 0.039 * h)}, Vec3(knee_x + 0.05 * h, side * half_hips, 0.0195 * h));

    const Vec3 shoulder_joint = local(Vec3(0, side * half_shoulders, shoulder + lift));
    const bool points = state.pointing && ((state.pointing->hand == "left") == (side > 0));
    Vec3 direction = base.linear() * Vec3(0, 0, -1);  // arms hang down
    if (points) {
      direction = state.pointing->target - shoulder_joint;
      if (direction.norm() < 1e-9) direction = base.linear() * Vec3::UnitX();
      direction.normalize();
    }
    const Vec3 elbow = shoulder_joint + upper_arm * direction;
    const Vec3 wrist = elbow + forearm * direction;
    body.parts.push_back(limb(s + "upper_arm", shoulder_joint, elbow, 0.025 * h));
    body.parts.push_back(limb(s + "forearm", elbow, wrist, 0.02 * h));
    Pose hand_pose = base;
    hand_pose.translation() = wrist + 0.35 * hand * direction;
    body.parts.push_back({s + "hand", std::make_shared<const Shape>(sdk::SphereShape{0.028 * h}), hand_pose, {}});
    if (points) {
      sdk::Viewpoint pointer;
      pointer.pose = lookingAlong(wrist + hand * direction, direction);
      pointer.field = {sdk::ViewField::Shape::Cone, kPointingAperture, kPointingAperture};
      pointer.ignored_parts = {s + "hand", s + "forearm"};
      body.pointing = pointer;
    }
  }

  // The gaze frame: at the eyes, towards the gaze target, or ahead and level.
  const Vec3 eyes = local(head + Vec3(0.6 * head_r, 0, 0));
  Vec3 gaze = base.linear().col(0);
  gaze.z() = 0;
  if (gaze.norm() < 1e-9) gaze = Vec3::UnitX();
  if (state.gaze_target && (*state.gaze_target - eyes).norm() > 1e-6) gaze = *state.gaze_target - eyes;
  body.eyes.pose = lookingAlong(eyes, gaze);
  body.eyes.field = {sdk::ViewField::Shape::Rectangle, kHumanFovH, kHumanFovV};
  body.eyes.ignored_parts = {"head"};
  body.attention = body.eyes;
  body.attention.field = {sdk::ViewField::Shape::Cone, kHumanFoa, kHumanFoa};
  body.collision_parts = body.parts;  // primitives already
  finish(body);
  return body;
}

std::shared_ptr<const RobotModel> RobotModel::load(const std::string& urdf_path, const MeshLimits& limits) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto status = fs::status(urdf_path, ec);
  if (status.type() == fs::file_type::not_found) throw InputError(urdf_path, 0, "URDF file not found");
  if (ec) throw InputError(urdf_path, 0, "URDF file cannot be opened: " + ec.message());
  // Only a regular file: a FIFO or a device would block or never end.
  if (!fs::is_regular_file(status)) throw InputError(urdf_path, 0, "the URDF path is not a regular file");
  const UrdfTextLimits text_limits;
  if (const auto bytes = fs::file_size(urdf_path, ec); !ec && bytes > text_limits.max_bytes)
    throw InputError(urdf_path, 0, "the URDF is " + std::to_string(bytes >> 20) + " MiB, more than the " +
                                       std::to_string(text_limits.max_bytes >> 20) + " MiB a URDF may be");
  // Loaded once per file while any robot uses it (its meshes are the expensive part).
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<const RobotModel>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(urdf_path); it != cache.end())
    if (auto model = it->second.lock()) return model;
  auto model = parse(urdf_path, limits);
  cache[urdf_path] = model;
  return model;
}

namespace {

// The URDF's text, checked to be UTF-8 without NUL bytes before the XML reader sees it: the
// reader (TinyXML) skips a multi-byte character by its lead byte alone, so a lead byte whose
// continuation bytes are missing makes it read past the end of the text.
std::string urdfText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "URDF file cannot be read");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path, 0, "URDF file cannot be read");
  std::size_t line = 1, line_start = 0;
  auto fail = [&](std::size_t at, const std::string& what) {
    std::ostringstream msg;
    msg << "not UTF-8 text: " << what << " (byte 0x" << std::hex << std::uppercase << std::setw(2) << std::setfill('0')
        << static_cast<unsigned>(static_cast<unsigned char>(text[at])) << std::dec << " at column " << at - line_start + 1
        << "); a URDF is XML, read as UTF-8";
    throw InputError(path, line, msg.str());
  };
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') {
      ++line;
      line_start = i + 1;
    }
    if (c == 0) fail(i, "a NUL byte");
    if (c < 0x80) {
      ++i;
      continue;
    }
    // The length of the character its lead byte announces, and the smallest code point of
    // that length (shorter encodings of it are refused).
    std::size_t length = 0;
    std::uint32_t code = 0, least = 0;
    if ((c & 0xE0) == 0xC0) length = 2, code = c & 0x1F, least = 0x80;
    else if ((c & 0xF0) == 0xE0) length = 3, code = c & 0x0F, least = 0x800;
    else if ((c & 0xF8) == 0xF0) length = 4, code = c & 0x07, least = 0x10000;
    else fail(i, "a byte that cannot start a character");
    if (i + length > text.size()) fail(i, "a character cut short by the end of the file");
    for (std::size_t k = 1; k < length; ++k) {
      const auto next = static_cast<unsigned char>(text[i + k]);
      if ((next & 0xC0) != 0x80) fail(i, "a character cut short");
      code = (code << 6) | (next & 0x3F);
    }
    if (code < least || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) fail(i, "an invalid character");
    i += length;
  }
  return text;
}

}  // namespace

std::shared_ptr<const RobotModel> RobotModel::parse(const std::string& urdf_path, const MeshLimits& limits) {
  namespace fs = std::filesystem;
  const std::string text = urdfText(urdf_path);
  checkUrdfText(urdf_path, text);  // size, nesting, attributes, one tree: before any XML parser
  if (limits.isolated) checkUrdfInImporter(urdf_path, text, limits);  // a parser crash ends the importer alone
  std::string parser_says;
  const urdf::ModelInterfaceSharedPtr urdf = parseUrdfModel(text, parser_says);
  if (!urdf) throw InputError(urdf_path, 0, "not a valid URDF: " + parser_says);
  auto model = std::make_shared<RobotModel>();
  model->file_ = urdf_path;
  if (!urdf->getRoot()) throw InputError(urdf_path, 0, "URDF has no root link");
  model->root_ = urdf->getRoot()->name;
  const fs::path dir = fs::path(urdf_path).parent_path();

  std::map<std::string, sdk::MeshShape> meshes;
  auto geometry = [&](const std::string& link, const urdf::GeometrySharedPtr& g, const urdf::Pose& origin,
                      std::vector<Geometry>& out, const char* what) {
    if (!g) return;
    Geometry geo{link, urdfPose(origin), {}, {}};
    auto size = [&](double v, const char* name) {
      if (!(std::isfinite(v) && v > 0.0 && v <= 2 * kSceneBoundMetres))
        throw InputError(urdf_path, 0,
                         std::string("link '") + link + "' " + what + ": " + name + " must be a positive finite size, not " +
                             std::to_string(v));
    };
    if (!geo.origin.matrix().allFinite() || geo.origin.translation().cwiseAbs().maxCoeff() > kSceneBoundMetres)
      throw InputError(urdf_path, 0, std::string("link '") + link + "' " + what + ": its origin is not a finite pose near the link");
    switch (g->type) {
      case urdf::Geometry::BOX: {
        const auto& b = static_cast<const urdf::Box&>(*g);
        size(b.dim.x, "the box's x size");
        size(b.dim.y, "the box's y size");
        size(b.dim.z, "the box's z size");
        geo.shape = std::make_shared<const Shape>(sdk::BoxShape{Vec3(b.dim.x, b.dim.y, b.dim.z)});
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(*g);
        size(c.radius, "the cylinder's radius");
        size(c.length, "the cylinder's length");
        geo.shape = std::make_shared<const Shape>(sdk::CylinderShape{c.radius, c.length});
        break;
      }
      case urdf::Geometry::SPHERE:
        size(static_cast<const urdf::Sphere&>(*g).radius, "the sphere's radius");
        geo.shape = std::make_shared<const Shape>(sdk::SphereShape{static_cast<const urdf::Sphere&>(*g).radius});
        break;
      case urdf::Geometry::MESH: {
        const auto& m = static_cast<const urdf::Mesh&>(*g);
        size(m.scale.x, "the mesh's x scale");
        size(m.scale.y, "the mesh's y scale");
        size(m.scale.z, "the mesh's z scale");
        if (m.filename.rfind("package://", 0) == 0 || m.filename.rfind("file://", 0) == 0)
          throw InputError(urdf_path, 0,
                           std::string("link '") + link + "' " + what + ": mesh URI '" + m.filename +
                               "' is not supported (give a path relative to the URDF file)");
        const std::string path = (fs::path(m.filename).is_absolute() ? fs::path(m.filename) : dir / m.filename)
                                     .lexically_normal()
                                     .string();
        auto it = meshes.find(path);
        if (it == meshes.end()) {
          try {
            it = meshes.emplace(path, loadMesh(path, 1.0, limits)).first;
          } catch (const InputError& e) {
            throw InputError(urdf_path, 0, std::string("link '") + link + "' " + what + ": " + e.what());
          }
        }
        sdk::MeshShape mesh = it->second;
        for (auto& v : mesh.vertices) v = v.cwiseProduct(Vec3(m.scale.x, m.scale.y, m.scale.z));
        geo.shape = std::make_shared<const Shape>(std::move(mesh));
        break;
      }
    }
    geo.local_box = localBox(*geo.shape);
    out.push_back(std::move(geo));
  };

  std::vector<urdf::LinkSharedPtr> links;
  urdf->getLinks(links);
  for (const auto& link : links) {
    model->links_[link->name] = true;
    for (const auto& v : link->visual_array)
      if (v) geometry(link->name, v->geometry, v->origin, model->visuals_, "visual");
    for (const auto& c : link->collision_array)
      if (c) geometry(link->name, c->geometry, c->origin, model->collisions_, "collision");
  }
  for (const auto& [name, j] : urdf->joints_) {
    Joint joint;
    joint.parent = j->parent_link_name;
    joint.child = j->child_link_name;
    joint.origin = urdfPose(j->parent_to_joint_origin_transform);
    joint.axis = Vec3(j->axis.x, j->axis.y, j->axis.z);
    if (!joint.origin.matrix().allFinite() || joint.origin.translation().cwiseAbs().maxCoeff() > kSceneBoundMetres)
      throw InputError(urdf_path, 0, "joint '" + name + "': its origin is not a finite pose near its parent link");
    if (joint.axis.allFinite() && joint.axis.norm() > 1e-9) joint.axis.normalize();
    switch (j->type) {
      case urdf::Joint::FIXED: joint.type = Joint::Type::Fixed; break;
      case urdf::Joint::REVOLUTE: joint.type = Joint::Type::Revolute; break;
      case urdf::Joint::CONTINUOUS: joint.type = Joint::Type::Continuous; break;
      case urdf::Joint::PRISMATIC: joint.type = Joint::Type::Prismatic; break;
      default:
        throw InputError(urdf_path, 0, "joint '" + name + "': type not supported (fixed, revolute, continuous, prismatic)");
    }
    // A moving joint turns or slides along its axis: a zero (or not finite) one is no axis.
    if (joint.type != Joint::Type::Fixed && !(joint.axis.allFinite() && joint.axis.norm() > 1e-9))
      throw InputError(urdf_path, 0,
                       "joint '" + name + "': the axis (" + std::to_string(j->axis.x) + ", " + std::to_string(j->axis.y) +
                           ", " + std::to_string(j->axis.z) + ") is not a direction (give a non-zero axis xyz)");
    if (j->limits) {
      joint.lower = j->limits->lower;
      joint.upper = j->limits->upper;
    }
    model->children_[joint.parent].push_back(name);
    model->joints_[name] = joint;
  }
  return model;
}

std::map<std::string, Pose> RobotModel::linkPoses(const Pose& base, const std::map<std::string, double>& joints) const {
  std::map<std::string, Pose> out;
  std::vector<std::pair<std::string, Pose>> stack{{root_, base}};
  while (!stack.empty()) {
    auto [link, pose] = stack.back();
    stack.pop_back();
    out[link] = pose;
    auto it = children_.find(link);
    if (it == children_.end()) continue;
    for (const auto& name : it->second) {
      const Joint& j = joints_.at(name);
      const auto value = joints.find(name);
      const double q = value == joints.end() ? defaultJointValue(j) : value->second;
      Pose motion = Pose::Identity();
      switch (j.type) {
        case Joint::Type::Fixed: break;
        case Joint::Type::Revolute:
        case Joint::Type::Continuous: motion.linear() = Eigen::AngleAxisd(q * M_PI / 180.0, j.axis).toRotationMatrix(); break;
        case Joint::Type::Prismatic: motion.translation() = q * j.axis; break;
      }
      stack.emplace_back(j.child, pose * j.origin * motion);
    }
  }
  return out;
}

namespace {
bool limited(const RobotModel::Joint& j) {
  return j.type == RobotModel::Joint::Type::Revolute || j.type == RobotModel::Joint::Type::Prismatic;
}
// Radians to the scenario's degrees for revolute joints; metres stay metres.
double shown(const RobotModel::Joint& j, double v) { return j.type == RobotModel::Joint::Type::Prismatic ? v : v * 180.0 / M_PI; }
}  // namespace

double defaultJointValue(const RobotModel::Joint& j) {
  if (!limited(j) || j.lower > j.upper) return 0.0;
  return std::clamp(0.0, shown(j, j.lower), shown(j, j.upper));
}

std::string jointValueProblem(const RobotModel& model, const std::string& name, double value) {
  if (!model.hasJoint(name)) {
    std::string names;
    for (const auto& [n, j] : model.joints())
      if (j.type != RobotModel::Joint::Type::Fixed) names += (names.empty() ? "" : ", ") + n;
    return "no joint '" + name + "' in " + model.file() + " (its moving joints: " + names + ")";
  }
  const auto& j = model.joints().at(name);
  if (j.type == RobotModel::Joint::Type::Fixed) return "joint '" + name + "' is fixed: it takes no value";
  if (!std::isfinite(value)) return "the value of joint '" + name + "' is not finite";
  // A continuous joint has no limits, but a turn of more than a million degrees is no reading.
  if (std::abs(value) > 1e6) return "the value of joint '" + name + "' is beyond +-1e6";
  if (limited(j) && j.lower <= j.upper) {
    const double lo = shown(j, j.lower), hi = shown(j, j.upper);
    if (value < lo - 1e-6 || value > hi + 1e-6) {
      std::ostringstream msg;
      msg << std::fixed << std::setprecision(2) << value << " is outside the limits of joint '" << name << "', [" << lo
          << ", " << hi << "] " << (j.type == RobotModel::Joint::Type::Prismatic ? "m" : "degrees");
      return msg.str();
    }
  }
  return "";
}

void checkRobotSpec(const RobotModel& model, const AgentSpec& spec) {
  for (const auto& [name, value] : spec.joints)
    if (const std::string problem = jointValueProblem(model, name, value); !problem.empty())
      throw UpdateError("joints." + name, problem);
  if (spec.camera && !spec.camera->link.empty() && !model.hasLink(spec.camera->link))
    throw UpdateError("camera.link", "'" + spec.camera->link + "' is not a link of " + model.file());
  for (std::size_t i = 0; i < spec.end_effectors.size(); ++i)
    if (!model.hasLink(spec.end_effectors[i]))
      throw UpdateError("end_effectors[" + std::to_string(i) + "]",
                        "'" + spec.end_effectors[i] + "' is not a link of " + model.file());
}

AgentBody robotBody(const Pose& base, const AgentSpec& spec, const RobotModel* model, const sdk::AgentState& state) {
  AgentBody body;
  std::map<std::string, Pose> links;
  if (model) {
    links = model->linkPoses(base, spec.joints);
    for (const auto& g : model->visuals())
      body.parts.push_back({g.link, g.shape, links.at(g.link) * g.origin, g.local_box});
    for (const auto& g : model->collisions())
      body.collision_parts.push_back({g.link, g.shape, links.at(g.link) * g.origin, g.local_box});
  }
  const CameraSpec camera = spec.camera.value_or(CameraSpec{"", translation(Vec3(0, 0, 1.0)), 60, 45, 30, 30});
  const Pose mount = camera.link.empty() ? base : links.at(camera.link);
  body.eyes.pose = mount * camera.offset;
  body.eyes.field = {sdk::ViewField::Shape::Rectangle, camera.fov_h, camera.fov_v};
  if (!camera.link.empty()) body.eyes.ignored_parts = {camera.link};
  body.attention = body.eyes;
  body.attention.field = {sdk::ViewField::Shape::Rectangle, camera.foa_h, camera.foa_v};
  // Gaze turns a robot's head only through its joints: the camera stays where its link is.
  (void)state.gaze_target;
  if (state.pointing) {
    std::string link = state.pointing->hand;
    if (link.empty() && !spec.end_effectors.empty()) link = spec.end_effectors.front();
    const Vec3 origin = links.count(link) ? links.at(link).translation() : body.eyes.pose.translation();
    sdk::Viewpoint pointer;
    pointer.pose = lookingAlong(origin, state.pointing->target - origin);
    pointer.field = {sdk::ViewField::Shape::Cone, kPointingAperture, kPointingAperture};
    if (links.count(link)) pointer.ignored_parts = {link};
    body.pointing = pointer;
  }
  finish(body);
  return body;
}

}  // namespace vantage::core

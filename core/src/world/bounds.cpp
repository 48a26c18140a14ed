#include "vantage/bounds.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace vantage::bounds {
namespace {

std::string number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace

std::string position(const Vec3& p) {
  if (!p.allFinite()) return "is not finite";
  if (p.cwiseAbs().maxCoeff() <= kSceneBoundMetres) return "";
  std::ostringstream out;
  out << "is outside the scene (" << p.x() << ", " << p.y() << ", " << p.z() << "): every coordinate must be within +-"
      << kSceneBoundMetres << " m";
  return out.str();
}

std::string pose(const Pose& p) {
  if (!p.matrix().allFinite()) return "is not finite";
  const Eigen::Matrix3d r = p.linear();
  // A rotation read from a unit quaternion is orthonormal to rounding; a sheared or scaled
  // matrix would make boxes and rays disagree.
  if (!(r * r.transpose()).isIdentity(1e-6) || std::abs(r.determinant() - 1.0) > 1e-6)
    return "is not a rigid transform (its rotation is not orthonormal)";
  if (const std::string problem = position(p.translation()); !problem.empty()) return "has a position that " + problem;
  return "";
}

std::string humanHeight(double metres) {
  if (std::isfinite(metres) && metres >= kMinHumanHeight && metres <= kMaxHumanHeight) return "";
  return "a human's height is from " + number(kMinHumanHeight) + " to " + number(kMaxHumanHeight) + " m, not " +
         number(metres);
}

std::string size(double metres) {
  if (std::isfinite(metres) && metres > 0.0 && metres <= kMaxSize) return "";
  return "must be a positive size up to " + number(kMaxSize) + " m, not " + number(metres);
}

std::string shape(const Shape& s) {
  if (const auto* b = std::get_if<sdk::BoxShape>(&s)) {
    for (int i = 0; i < 3; ++i)
      if (std::string p = size(b->size[i]); !p.empty()) return "box[" + std::to_string(i) + "] " + p;
  } else if (const auto* c = std::get_if<sdk::CylinderShape>(&s)) {
    if (std::string p = size(c->radius); !p.empty()) return "cylinder radius " + p;
    if (std::string p = size(c->height); !p.empty()) return "cylinder height " + p;
  } else if (const auto* sp = std::get_if<sdk::SphereShape>(&s)) {
    if (std::string p = size(sp->radius); !p.empty()) return "sphere radius " + p;
  } else if (const auto* m = std::get_if<sdk::MeshShape>(&s)) {
    if (!(std::isfinite(m->scale) && m->scale > 0.0 && m->scale <= kMaxSize))
      return "mesh scale must be a positive finite number up to " + number(kMaxSize) + ", not " + number(m->scale);
    if (m->triangles.empty() && !m->vertices.empty()) return "mesh has vertices but no triangles";
    for (std::size_t i = 0; i < m->vertices.size(); ++i)
      if (!m->vertices[i].allFinite() || m->vertices[i].cwiseAbs().maxCoeff() > kMaxSize)
        return "mesh vertex " + std::to_string(i) + " must be finite and within +-" + number(kMaxSize) + " m of the entity";
    for (std::size_t i = 0; i < m->triangles.size(); ++i)
      for (auto v : m->triangles[i])
        if (v >= m->vertices.size())
          return "mesh triangle " + std::to_string(i) + " names vertex " + std::to_string(v) + " of " +
                 std::to_string(m->vertices.size());
    if (m->triangles.empty())
      if (std::string p = path(m->path); !p.empty()) return "mesh path " + p;
  }
  return "";
}

std::string id(const std::string& id) {
  if (id.empty()) return "an id must not be empty";
  if (id.size() > kMaxIdBytes) return "an id is at most " + std::to_string(kMaxIdBytes) + " bytes, not " + std::to_string(id.size());
  const bool word = std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
  if (!word) return "'" + id + "' is not an id (letters, digits and _)";
  if (id == "true" || id == "false") return "'" + id + "' is a value facts use (isVisible true): not an entity id";
  if (id == "world") return "'world' is the world frame: not an entity id";
  return "";
}

std::string humanHand(const std::string& hand) {
  if (hand == "left" || hand == "right") return "";
  return "a human points with 'left' or 'right', not '" + hand + "'";
}

std::string path(const std::string& path) {
  if (path.empty()) return "must not be empty";
  if (path.find('\0') != std::string::npos) return "holds a NUL byte";
  if (path.size() > 4096) return "is longer than 4096 bytes";
  return "";
}

PartProblem camera(const CameraSpec& camera) {
  const struct {
    const char* field;
    double h, v;
  } fields[] = {{"fov", camera.fov_h, camera.fov_v}, {"foa", camera.foa_h, camera.foa_v}};
  for (const auto& f : fields) {
    for (double angle : {f.h, f.v})
      if (!(std::isfinite(angle) && angle > 0.0)) return {f.field, "field angles are above 0 degrees, not " + number(angle)};
    if (f.h >= 180.0 || f.v >= 180.0)
      return {f.field, "a camera's field is below 180 degrees either way (got " + number(f.h) + " x " + number(f.v) +
                           "); a wider sensor is several cameras"};
  }
  if (camera.foa_h > camera.fov_h || camera.foa_v > camera.fov_v)
    return {"foa", "the field of attention lies within the field of view (" + number(camera.fov_h) + " x " +
                       number(camera.fov_v) + " degrees)"};
  if (std::string p = pose(camera.offset); !p.empty()) return {"pose", "the camera's offset " + p};
  return {};
}

}  // namespace vantage::bounds

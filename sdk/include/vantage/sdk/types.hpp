#pragma once
/// @file types.hpp
/// @brief Basic geometric and identity types shared by the core and relation plugins.

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace vantage::sdk {

/// Identifier of an entity (object or agent): letters, digits and `_`.
using EntityId = std::string;
/// A point or direction in metres, world frame (x forward, y left, z up).
using Vec3 = Eigen::Vector3d;
/// A rigid transform from an entity's frame to the world frame.
using Pose = Eigen::Isometry3d;

/// What an entity is. Humans and robots are both agents.
enum class EntityKind { Object, Human, Robot };

/// True for humans and robots.
constexpr bool isAgent(EntityKind kind) { return kind != EntityKind::Object; }

/// Human posture, which scales where the eyes and hands are.
enum class Posture { Standing, Sitting };

/// A world-aligned bounding box.
struct Aabb {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();

  Vec3 center() const { return 0.5 * (min + max); }
  Vec3 size() const { return max - min; }
  double volume() const {
    const Vec3 s = size();
    return s.x() * s.y() * s.z();
  }
  /// The largest of the three extents.
  double largestDimension() const { return size().maxCoeff(); }
  /// This box grown by @p margin on every side.
  Aabb expanded(double margin) const {
    return {min.array() - margin, max.array() + margin};
  }
  /// True when the two boxes share at least one point (touching counts).
  bool intersects(const Aabb& other) const {
    return (min.array() <= other.max.array()).all() && (other.min.array() <= max.array()).all();
  }
  /// True when @p inner lies inside this box grown by @p tolerance.
  bool contains(const Aabb& inner, double tolerance = 0.0) const {
    return (inner.min.array() >= min.array() - tolerance).all() &&
           (inner.max.array() <= max.array() + tolerance).all();
  }
  /// Smallest distance between the two boxes (0 when they intersect).
  double distanceTo(const Aabb& other) const {
    const Vec3 gap = (other.min - max).cwiseMax(min - other.max).cwiseMax(Vec3::Zero());
    return gap.norm();
  }
};

/// A box of the given size along x, y, z, centred on the entity's pose.
struct BoxShape {
  Vec3 size = Vec3::Zero();
};
/// A cylinder along the entity's z axis, centred on its pose.
struct CylinderShape {
  double radius = 0.0;
  double height = 0.0;
};
/// A sphere centred on the entity's pose.
struct SphereShape {
  double radius = 0.0;
};
/// A triangle mesh in the entity's frame, already scaled.
struct MeshShape {
  std::string path;  ///< the file it was loaded from
  double scale = 1.0;
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};
/// No geometry (an agent without a body model, for instance).
struct NoShape {};

/// The geometry of an entity in its own frame.
using Shape = std::variant<NoShape, BoxShape, CylinderShape, SphereShape, MeshShape>;

/// Kind of a perception-driven change to an entity, used to declare dependencies.
enum class Aspect : std::uint8_t {
  Pose = 1 << 0,      ///< where it is
  Shape = 1 << 1,     ///< its geometry
  Gaze = 1 << 2,      ///< where an agent looks
  Pointing = 1 << 3,  ///< whether and where an agent points
};

/// A set of aspects.
using AspectMask = std::uint8_t;

constexpr AspectMask operator|(Aspect a, Aspect b) {
  return static_cast<AspectMask>(static_cast<AspectMask>(a) | static_cast<AspectMask>(b));
}
constexpr bool has(AspectMask mask, Aspect a) { return (mask & static_cast<AspectMask>(a)) != 0; }

/// Printable name of an aspect ("pose", "shape", "gaze", "pointing").
inline const char* toString(Aspect aspect) {
  switch (aspect) {
    case Aspect::Pose: return "pose";
    case Aspect::Shape: return "shape";
    case Aspect::Gaze: return "gaze";
    case Aspect::Pointing: return "pointing";
  }
  return "?";
}

/// Printable name of an entity kind ("object", "human", "robot").
inline const char* toString(EntityKind kind) {
  switch (kind) {
    case EntityKind::Object: return "object";
    case EntityKind::Human: return "human";
    case EntityKind::Robot: return "robot";
  }
  return "?";
}

/// Printable name of a posture ("standing", "sitting"): what scenarios and vantage.v1 write.
inline const char* toString(Posture posture) { return posture == Posture::Sitting ? "sitting" : "standing"; }

/// The posture a name gives, or what is wrong with the name (every reader of perception
/// says the same): @p posture is set only when "" is returned.
inline std::string readPosture(const std::string& name, Posture& posture) {
  if (name == "standing") posture = Posture::Standing;
  else if (name == "sitting") posture = Posture::Sitting;
  else return "expected 'standing' or 'sitting', got '" + name + "'";
  return "";
}

}  // namespace vantage::sdk

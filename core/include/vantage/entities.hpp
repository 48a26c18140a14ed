#pragma once
/// @file entities.hpp
/// @brief What perception reports: objects and agents as the embedding API takes them.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "vantage/sdk/scene_view.hpp"
#include "vantage/sdk/types.hpp"

namespace vantage {

/// Every coordinate of a position (entity, gaze or pointing target) lies within this many
/// metres of the origin: beyond it, single-precision ray casting turns geometry into nonsense.
inline constexpr double kSceneBoundMetres = 1e4;

using sdk::EntityId;
using sdk::EntityKind;
using sdk::Pose;
using sdk::Shape;
using sdk::Vec3;

/// A perceived object. A mesh shape may give only `path` and `scale`: the engine loads it.
struct ObjectSpec {
  EntityId id;
  Shape shape;
  Pose pose = Pose::Identity();
  bool movable = true;  ///< false: furniture
  /// How viewers draw it: red, green, blue in [0, 1]; absent, a colour of its own from its id.
  std::optional<Vec3> color = std::nullopt;
};

/// A robot's camera: a link (or the base) plus an offset, with its fields.
struct CameraSpec {
  std::string link;                  ///< empty: the robot's base
  Pose offset = Pose::Identity();
  double fov_h = 60.0, fov_v = 45.0; ///< field of view, degrees
  double foa_h = 30.0, foa_v = 30.0; ///< field of attention, degrees

  /// The field of attention, when none is given: the default, narrowed to the field of view.
  void narrowAttention() {
    foa_h = foa_h < fov_h ? foa_h : fov_h;
    foa_v = foa_v < fov_v ? foa_v : fov_v;
  }
};

/// A perceived agent.
struct AgentSpec {
  EntityId id;
  EntityKind kind = EntityKind::Human;
  Pose pose = Pose::Identity();
  sdk::AgentState state;
  // Robots:
  std::string urdf;                          ///< absolute path, empty without an arm model
  std::map<std::string, double> joints;      ///< as written: degrees (revolute), metres (prismatic)
  std::optional<CameraSpec> camera;
  std::vector<std::string> end_effectors;
};

}  // namespace vantage

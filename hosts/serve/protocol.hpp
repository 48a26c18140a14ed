#pragma once
// The vantage.v1 protocol's JSON: perception updates in (poses in the layout of
// geometry_msgs/TransformStamped), facts, answers and deltas out. Parsing errors are
// vantage::UpdateError naming the JSON path of the field at fault.

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "vantage/bounds.hpp"
#include "vantage/engine.hpp"
#include "vantage/error.hpp"
#include "vantage/host/fact_json.hpp"

namespace vantage::serve {

using Json = nlohmann::ordered_json;

/// How poses are read.
struct FrameConvention {
  std::string world = "world";  ///< the fixed frame; "" is taken as it too
  double quaternion_tolerance = 1e-3;  ///< |norm - 1| above this is an error, below it is normalized
  double scene_bound = kSceneBoundMetres;  ///< metres: a translation beyond this on any axis is an error
};

/// A parsed `update` message.
struct ParsedUpdate {
  PerceptionUpdate update;
  std::optional<double> time;   ///< the message's `time`
  std::optional<double> stamp;  ///< the latest header stamp, when any is non-zero
  std::string tag;
};

/// Reads an `update` message against the engine's current scene (frames may name entities).
/// Relative paths (meshes, URDFs) are resolved against @p base_dir.
ParsedUpdate parseUpdate(const Json& message, const Engine& engine, const FrameConvention& frames,
                         const std::string& base_dir);

/// geometry_msgs/Transform (`{translation{x,y,z}, rotation{x,y,z,w}}`) to a pose.
Pose parseTransform(const Json& transform, const std::string& field, const FrameConvention& frames);
/// A pose as geometry_msgs/Transform.
Json transformJson(const Pose& pose);

/// The most nesting levels of arrays and objects a message may have.
inline constexpr int kMaxJsonDepth = 64;

/// Parses one message as strict JSON: a key repeated in one object (`{"op":"ping","op":"update"}`)
/// is an error naming the key, as is nesting deeper than kMaxJsonDepth. Throws UpdateError
/// with the key's path as its field, or std::invalid_argument for malformed JSON.
Json parseMessage(const std::string& text);

/// A required member of @p object of the given JSON type, else UpdateError naming it.
const Json& member(const Json& object, const std::string& key, const std::string& field, Json::value_t type);
/// A number that must be finite.
double finiteNumber(const Json& value, const std::string& field);
/// A string member, when present (else nullopt); UpdateError when present but not a string.
std::optional<std::string> optionalString(const Json& object, const std::string& key, const std::string& field);

}  // namespace vantage::serve

#pragma once
// Admission: one perception update checked against the scene, then applied whole. Every
// check a perception update gets, from a scenario step, a live host's message or the C++
// API, is here: ids, poses, shapes, colours, heights, gaze and pointing targets, postures,
// joints against the robot's URDF, and that every entity named exists (or is added by the
// same update). Nothing is applied unless everything is valid.

#include <functional>

#include "vantage/mesh_import.hpp"
#include "vantage/perception.hpp"
#include "world/scene.hpp"

namespace vantage::core {

/// An update that passed every check: its new entities are built (meshes loaded, URDFs
/// read), and applying it cannot fail.
class AdmittedUpdate {
 public:
  /// Applies the update to the scene it was checked against: removals, additions, moves,
  /// agent states, in that order. @p before_remove is called with each id about to go.
  void applyTo(Scene& scene, const std::function<void(const EntityId&)>& before_remove = {}) &&;

 private:
  friend AdmittedUpdate admit(const Scene&, const PerceptionUpdate&, const MeshLimits&);
  const PerceptionUpdate* update_ = nullptr;
  std::vector<Entity> added_;
};

/// Checks @p update against @p scene; throws UpdateError naming the item's field (or
/// InputError naming a mesh or URDF file, its field set) at the first problem. The update
/// must outlive the result.
AdmittedUpdate admit(const Scene& scene, const PerceptionUpdate& update, const MeshLimits& limits);

/// The field an item is named by: its own, or `list[index]`.
std::string itemField(const std::string& given, const char* list, std::size_t index);

}  // namespace vantage::core

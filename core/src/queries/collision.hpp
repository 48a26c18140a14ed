#pragma once
// The FCL geometry of the scene: entities' shapes, agents' body parts and chain links. Built
// serially by prepare() before a step; read, never changed, while the step's queries run.

#include <map>
#include <memory>

#include "world/kinematics.hpp"
#include "world/scene.hpp"

namespace fcl {
template <typename S>
class CollisionGeometry;
}

namespace vantage::core {

using CollisionGeometryPtr = std::shared_ptr<fcl::CollisionGeometry<double>>;

// An entity's geometry placed at @c pose, with its own shape or, when @c shape is set, another
// one (what an agent believes of it).
struct Placement {
  const Entity* entity;
  Pose pose;
  const Shape* shape = nullptr;
};

class CollisionShapes {
 public:
  CollisionShapes();
  ~CollisionShapes();
  CollisionShapes(const CollisionShapes&) = delete;
  CollisionShapes& operator=(const CollisionShapes&) = delete;

  // Brings the geometry up to date with @p scene (entities added, reshaped or gone, new
  // body parts) and with the links of @p chains. Not thread-safe: call it between steps.
  void prepare(const Scene& scene);
  void prepare(const std::vector<KinematicChain>& chains);
  // The same for one entity that changed (added, moved, reshaped), or went.
  void update(const Entity& e);
  void forget(const EntityId& id) { entities_.erase(id); }
  // Drops the geometry of body parts no body or chain holds any more (a human's body is
  // rebuilt, with new parts, whenever the human moves): what is kept stays bounded.
  void sweep();

  // The geometry of @p e's shape. Safe from any number of threads: one prepare() saw is
  // read; one it did not see (a query outside a step) is built for this call alone.
  CollisionGeometryPtr of(const Entity& e) const;
  // The geometry of a body part or chain link shape.
  CollisionGeometryPtr of(const std::shared_ptr<const Shape>& part) const;

  // Distance between two entities' shapes (0 when they touch or overlap).
  double distance(const Entity& a, const Entity& b) const;
  double distance(const Placement& a, const Placement& b) const;

 private:
  struct Cached {
    std::uint64_t shape_revision = 0;
    CollisionGeometryPtr geometry;
  };
  std::map<EntityId, Cached> entities_;
  // By shape address; the entry holds the shape, so the address stays its own.
  std::map<const Shape*, std::pair<std::shared_ptr<const Shape>, CollisionGeometryPtr>> parts_;
};

}  // namespace vantage::core

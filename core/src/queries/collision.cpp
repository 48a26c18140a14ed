#include "queries/collision.hpp"

#include <fcl/fcl.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>

#include "world/overloaded.hpp"

namespace vantage::core {
namespace {

CollisionGeometryPtr makeGeometry(const Shape& shape) {
  using Ptr = CollisionGeometryPtr;
  return std::visit(
      Overloaded{
          // An entity without geometry is a point for distance purposes.
          [](const sdk::NoShape&) -> Ptr { return std::make_shared<fcl::Sphered>(1e-6); },
          [](const sdk::BoxShape& b) -> Ptr {
            return std::make_shared<fcl::Boxd>(b.size.x(), b.size.y(), b.size.z());
          },
          [](const sdk::CylinderShape& c) -> Ptr {
            return std::make_shared<fcl::Cylinderd>(c.radius, c.height);
          },
          [](const sdk::SphereShape& s) -> Ptr { return std::make_shared<fcl::Sphered>(s.radius); },
          [](const sdk::MeshShape& m) -> Ptr {
            auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
            std::vector<fcl::Triangle> triangles;
            triangles.reserve(m.triangles.size());
            for (const auto& t : m.triangles) triangles.emplace_back(t[0], t[1], t[2]);
            model->beginModel();
            model->addSubModel(m.vertices, triangles);
            model->endModel();
            return model;
          },
      },
      shape);
}
}  // namespace

CollisionShapes::CollisionShapes() = default;
CollisionShapes::~CollisionShapes() = default;

void CollisionShapes::prepare(const Scene& scene) {
  for (auto it = entities_.begin(); it != entities_.end();)
    it = scene.contains(it->first) ? std::next(it) : entities_.erase(it);
  for (const auto& id : scene.entities()) update(scene.entity(id));
}

void CollisionShapes::update(const Entity& e) {
  Cached& c = entities_[e.id];
  if (!c.geometry || c.shape_revision != e.shape_revision) c = {e.shape_revision, makeGeometry(e.shape)};
  if (e.body)
    for (const auto& part : e.body->collision_parts)
      if (!parts_.count(part.shape.get())) parts_[part.shape.get()] = {part.shape, makeGeometry(*part.shape)};
}

void CollisionShapes::sweep() {
  for (auto it = parts_.begin(); it != parts_.end();)
    it = it->second.first.use_count() == 1 ? parts_.erase(it) : std::next(it);
}

void CollisionShapes::prepare(const std::vector<KinematicChain>& chains) {
  for (const auto& chain : chains)
    for (const auto& joint : chain.joints)
      for (const auto& g : joint.geometry)
        if (!parts_.count(g.shape.get())) parts_[g.shape.get()] = {g.shape, makeGeometry(*g.shape)};
}

CollisionGeometryPtr CollisionShapes::of(const Entity& e) const {
  if (auto it = entities_.find(e.id); it != entities_.end() && it->second.shape_revision == e.shape_revision)
    return it->second.geometry;
  return makeGeometry(e.shape);
}

CollisionGeometryPtr CollisionShapes::of(const std::shared_ptr<const Shape>& part) const {
  if (auto it = parts_.find(part.get()); it != parts_.end()) return it->second.second;
  return makeGeometry(*part);
}

double CollisionShapes::distance(const Entity& a, const Entity& b) const {
  return distance(Placement{&a, a.pose}, Placement{&b, b.pose});
}

double CollisionShapes::distance(const Placement& a, const Placement& b) const {
  // The geometry form: a CollisionObject would write the shared geometry's bounding box,
  // which other threads read.
  const CollisionGeometryPtr ga = a.shape ? makeGeometry(*a.shape) : of(*a.entity);
  const CollisionGeometryPtr gb = b.shape ? makeGeometry(*b.shape) : of(*b.entity);
  fcl::DistanceRequestd request;
  request.enable_nearest_points = false;
  request.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::DistanceResultd result;
  fcl::distance(ga.get(), a.pose, gb.get(), b.pose, request, result);
  return std::max(0.0, result.min_distance);
}

}  // namespace vantage::core

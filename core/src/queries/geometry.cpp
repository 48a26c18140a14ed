#include "queries/geometry.hpp"

#include <algorithm>

namespace vantage::core {

Geometry::~Geometry() = default;

void Geometry::sync() {
  const std::uint64_t epoch = rays_.epoch();
  rays_.sync(scene_);
  // The collision shapes and chains of every entity the first time, then of those the ray
  // scene saw change (each sync is one epoch of its change log).
  auto prepare = [&](const Entity& e) {
    shapes_.update(e);
    if (e.body) shapes_.prepare(reach_.chainsOf(e));
  };
  if (!prepared_) {
    for (const auto& id : scene_.entities()) prepare(scene_.entity(id));
    prepared_ = true;
  } else if (rays_.epoch() != epoch) {
    for (const auto& id : rays_.lastChanged()) {
      if (scene_.contains(id)) prepare(scene_.entity(id));
      else shapes_.forget(id);
    }
    shapes_.sweep();
  }
  bool gone = false;
  for (const auto& id : rays_.lastChanged()) gone = gone || !scene_.contains(id);
  if (gone) {
    views_.forget([&](const EntityId& id) { return !scene_.contains(id); });
    reach_.forgetWarmStartsOfGone();
  }
}

double Geometry::distance(const EntityId& a, const EntityId& b) const {
  // Through the view, so that dependency audits see the pose and shape reads.
  (void)scene_.box(a);
  (void)scene_.box(b);
  return shapes_.distance(scene_.entity(a), scene_.entity(b));
}

std::optional<EntityId> Geometry::alongAxis(const EntityId& viewer, const sdk::Viewpoint& from) const {
  (void)scene_.pose(viewer);  // the reads, for dependency audits
  const Vec3 forward = from.pose.linear().col(0);
  const auto hit = rays_.cast(from.pose.translation(), forward.normalized(), viewer, from.ignored_parts);
  if (!hit) return std::nullopt;
  return *hit->entity;
}

std::optional<sdk::Viewpoint> Geometry::viewpoint(const EntityId& agent, sdk::ViewKind kind) const {
  const Entity& e = scene_.entity(agent);
  if (!e.body) throw std::out_of_range("'" + agent + "' is not an agent: it has no viewpoint");
  (void)scene_.pose(agent);  // the reads, for dependency audits
  (void)scene_.shape(agent);
  (void)scene_.agent(agent);
  switch (kind) {
    case sdk::ViewKind::Eyes: return e.body->eyes;
    case sdk::ViewKind::Attention: return e.body->attention;
    case sdk::ViewKind::Pointing: return e.body->pointing;
  }
  return std::nullopt;
}

double ModedGeometry::distance(const EntityId& a, const EntityId& b) const { return geometry_.distance(a, b); }
std::optional<sdk::Viewpoint> ModedGeometry::viewpoint(const EntityId& agent, sdk::ViewKind kind) const {
  return geometry_.viewpoint(agent, kind);
}
sdk::Visibility ModedGeometry::visibility(const EntityId& viewer, const sdk::Viewpoint& from, const EntityId& target,
                                          double threshold) const {
  return geometry_.visibility(viewer, from, target, threshold, mode_);
}
std::optional<EntityId> ModedGeometry::alongAxis(const EntityId& viewer, const sdk::Viewpoint& from) const {
  return geometry_.alongAxis(viewer, from);
}
sdk::Reach Geometry::reach(const EntityId& agent, const EntityId& target, const sdk::ReachOptions& options) const {
  return reach_.reach(agent, target, options);
}

sdk::Reach ModedGeometry::reach(const EntityId& agent, const EntityId& target, const sdk::ReachOptions& options) const {
  return geometry_.reach(agent, target, options);
}

}  // namespace vantage::core

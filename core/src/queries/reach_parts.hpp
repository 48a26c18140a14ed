#pragma once
// What the reach search shares between its checks of a posture (reach.cpp) and its search
// (reach_search.cpp): the search's constants, FCL contact helpers, and the obstacle field of
// one query.

#include <fcl/fcl.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "queries/reach.hpp"

namespace vantage::core {
namespace reach_detail {


inline constexpr double kAvoidanceMargin = 0.03;  // links closer than this to an obstacle are pushed away
inline constexpr int kRefineIterations = 80;      // of a collision-aware run from a colliding posture
inline constexpr double kOverlapSlack = 0.005;     // deeper than its start by this much, a tolerated overlap is a contact
inline constexpr double kSelfSpare = 0.01;         // a limb pressing on its own body is pushed back this short of its allowance

inline bool collide(const std::shared_ptr<fcl::CollisionGeometry<double>>& a, const Pose& pa,
             const std::shared_ptr<fcl::CollisionGeometry<double>>& b, const Pose& pb) {
  // The geometry form: a CollisionObject would write the shared geometry's bounding box.
  fcl::CollisionRequestd request;
  request.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::CollisionResultd result;
  return fcl::collide(a.get(), pa, b.get(), pb, request, result) > 0;
}

// The deepest contact between two geometries; 0 when they do not touch.
inline double contactDepth(const std::shared_ptr<fcl::CollisionGeometry<double>>& a, const Pose& pa,
                    const std::shared_ptr<fcl::CollisionGeometry<double>>& b, const Pose& pb) {
  fcl::CollisionRequestd request(16, true);
  request.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::CollisionResultd result;
  if (fcl::collide(a.get(), pa, b.get(), pb, request, result) == 0) return 0.0;
  double depth = 0.0;
  for (std::size_t i = 0; i < result.numContacts(); ++i) {
    const double d = result.getContact(i).penetration_depth;
    if (std::isfinite(d)) depth = std::max(depth, d);
  }
  return depth;
}

inline double boxDistance(const sdk::Aabb& box, const Vec3& p) { return (p.cwiseMax(box.min).cwiseMin(box.max) - p).norm(); }

// FNV-1a: a seed for the random restarts that is the same on every platform.
inline std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  return h;
}

}  // namespace reach_detail

using namespace reach_detail;  // the obstacle field below uses them

template <class F>
void ReachSearch::forEachCollisionShape(const Entity& e, F&& f) const {
  if (e.body) {
    for (const auto& part : e.body->collision_parts)
      if (f(shapes_.of(part.shape), part.pose, worldBox(*part.shape, part.local_box, part.pose))) return;
  } else if (!std::holds_alternative<sdk::NoShape>(e.shape)) {
    f(shapes_.of(e), e.pose, e.world_box);
  }
}

// The environment of one query, gathered once: what is near the chain's workspace, and the
// push away from it of the chain's proxy spheres.
class ReachSearch::ObstacleField final : public Avoidance {
 public:
  ObstacleField(const ReachSearch& geometry, const Entity& agent, const KinematicChain& chain, const EntityId& target,
                const StartOverlaps& tolerated)
      : chain_(chain) {
    const sdk::Aabb target_box = geometry.scene_.entity(target).world_box;
    const Vec3 root = (agent.pose * chain.root).translation();
    const sdk::Aabb workspace{root.array() - (chain.reach + kAvoidanceMargin),
                              root.array() + (chain.reach + kAvoidanceMargin)};
    for (const auto& [id, e] : geometry.scene_.all()) {
      if (id == agent.id || id == target || !e.world_box.intersects(workspace)) continue;
      // The links that already overlapped it are not pushed out of it.
      std::set<std::size_t> spared;
      for (std::size_t f = 0; f < chain.joints.size(); ++f)
        for (const auto& g : chain.joints[f].geometry)
          if (tolerated.count({id, g.link})) spared.insert(f);
      geometry.forEachCollisionShape(e, [&](auto shape, const Pose& pose, const sdk::Aabb& box) {
        // What the target stands on or lies over: the arm comes to it from above.
        const bool supports = target_box.min.z() >= box.max.z() - 0.01 && target_box.max.x() > box.min.x() &&
                              target_box.min.x() < box.max.x() && target_box.max.y() > box.min.y() &&
                              target_box.min.y() < box.max.y();
        obstacles_.push_back({std::move(shape), pose, box, spared, {}, supports});
        return false;
      });
    }
    // In an order of their geometry, not of their ids: the pushes add up the same whatever
    // the entities are called or when they were added.
    std::sort(obstacles_.begin(), obstacles_.end(), [](const Obstacle& a, const Obstacle& b) {
      return std::lexicographical_compare(a.box.min.data(), a.box.min.data() + 3, b.box.min.data(), b.box.min.data() + 3) ||
             (a.box.min == b.box.min &&
              std::lexicographical_compare(a.box.max.data(), a.box.max.data() + 3, b.box.max.data(), b.box.max.data() + 3));
    });
    for (const auto& proxy : chain.proxies) spheres_.push_back(std::make_shared<fcl::Sphered>(proxy.radius));
    if (!chain.avoids_itself) return;
    // The agent's own body: the parts that stay put (a person's legs) like the environment,
    // the chain's links two or more joints back as they move (the torso and the head for the
    // arm), each only for the links it may not be passed through by.
    auto allowedEverywhere = [&](const std::string& part, std::size_t frame) {
      return std::all_of(chain.joints[frame].geometry.begin(), chain.joints[frame].geometry.end(),
                         [&](const ChainGeometry& g) { return std::isinf(chain.allowedContact(g.link, part)); });
    };
    if (agent.body)
      for (const auto& part : agent.body->collision_parts) {
        if (!chain.still_parts.count(part.name)) continue;
        std::set<std::size_t> spared;
        for (std::size_t f = 0; f < chain.joints.size(); ++f)
          if (allowedEverywhere(part.name, f)) spared.insert(f);
        obstacles_.push_back({geometry.shapes_.of(part.shape), part.pose, worldBox(*part.shape, part.local_box, part.pose),
                              spared, part.name, false});
      }
    for (std::size_t f = 0; f < chain.joints.size(); ++f)
      for (const auto& g : chain.joints[f].geometry) {
        const sdk::Aabb local = localBox(*g.shape);
        moving_.push_back({f, geometry.shapes_.of(g.shape), g.offset, g.offset * local.center(), 0.5 * local.size().norm(), g.link});
      }
  }

  bool empty() const { return obstacles_.empty() && moving_.empty(); }

  void pushes(const Pose* frames, std::size_t count, std::vector<Push>& out) const override {
    out.clear();
    for (std::size_t k = 0; k < chain_.proxies.size(); ++k) {
      const auto& proxy = chain_.proxies[k];
      if (proxy.frame >= count) continue;
      const Vec3 centre = frames[proxy.frame] * proxy.centre;
      for (const auto& o : obstacles_) {
        const double within = pushedWithin(o.own_part, proxy.link);
        if (o.spared.count(proxy.frame) || boxDistance(o.box, centre) > proxy.radius + within) continue;
        Pose at = Pose::Identity();
        at.translation() = centre;
        auto [d, direction] = separation(*spheres_[k], at, *o.geometry, o.pose, centre - o.box.center());
        if (!std::isfinite(d) || d >= within) continue;
        // A link in what supports the target leaves it through its top, the target's side: out
        // of the nearest face it could end under the table with the hand above it.
        if (o.supports && d < 0 && centre.z() < o.box.max.z() + proxy.radius) {
          direction = Vec3::UnitZ();
          d = std::min(d, centre.z() - proxy.radius - o.box.max.z());
        }
        out.push_back({proxy.frame, 0, centre, direction, within - d});
      }
      // Links of the chain itself, moved only by the joints between the two.
      for (const auto& m : moving_) {
        if (proxy.frame < m.frame + 2 || m.frame >= count || !std::isfinite(chain_.allowedContact(m.link, proxy.link)))
          continue;
        const Pose pose = frames[m.frame] * m.offset;
        const double within = pushedWithin(m.link, proxy.link);
        if ((frames[m.frame] * m.centre - centre).norm() > m.radius + proxy.radius + within) continue;
        Pose at = Pose::Identity();
        at.translation() = centre;
        const auto [d, direction] = separation(*spheres_[k], at, *m.geometry, pose, centre - pose.translation());
        if (!std::isfinite(d) || d >= within) continue;
        out.push_back({proxy.frame, m.frame + 1, centre, direction, within - d});
      }
    }
  }

  // The signed distance from a proxy sphere to a geometry and the unit direction that takes
  // the sphere away. Apart: the distance and nearest points (closed form for primitives).
  // Touching or penetrating: the contact's depth and normal, so the push grows with the depth.
  // @p fallback: the direction when the geometry gives none.
  static std::pair<double, Vec3> separation(const fcl::CollisionGeometry<double>& sphere, const Pose& at,
                                            const fcl::CollisionGeometry<double>& g, const Pose& pose, Vec3 fallback) {
    fcl::DistanceRequestd request(true);
    request.gjk_solver_type = fcl::GST_LIBCCD;
    fcl::DistanceResultd result;
    fcl::distance(&sphere, at, &g, pose, request, result);
    double d = result.min_distance;
    Vec3 direction = result.nearest_points[0] - result.nearest_points[1];
    if (!(d > 1e-6)) {
      fcl::CollisionRequestd contact_request(4, true);
      contact_request.gjk_solver_type = fcl::GST_LIBCCD;
      fcl::CollisionResultd contact;
      fcl::collide(&sphere, at, &g, pose, contact_request, contact);
      d = 0;
      direction = Vec3::Zero();
      for (std::size_t c = 0; c < contact.numContacts(); ++c) {
        const auto& point = contact.getContact(c);
        if (!std::isfinite(point.penetration_depth) || !point.normal.allFinite()) continue;
        if (-point.penetration_depth < d || direction.isZero()) {
          d = -point.penetration_depth;
          direction = -point.normal;  // the normal points from the sphere into the obstacle
        }
      }
    }
    if (!direction.allFinite() || direction.norm() < 1e-9) direction = fallback;
    if (!direction.allFinite() || direction.norm() < 1e-9) direction = Vec3::UnitZ();
    return {d, direction.normalized()};
  }

  // Whether @p p lies inside an obstacle's box (an approach from there makes no sense).
  bool blocked(const Vec3& p) const {
    return std::any_of(obstacles_.begin(), obstacles_.end(), [&](const Obstacle& o) { return boxDistance(o.box, p) == 0; });
  }

 private:
  struct Obstacle {
    std::shared_ptr<fcl::CollisionGeometry<double>> geometry;
    Pose pose;
    sdk::Aabb box;
    std::set<std::size_t> spared;  // chain frames that overlapped it at the start
    std::string own_part;          // of the agent's body, or empty
    bool supports = false;         // the target rests on it or lies above it
  };
  // Within how far of @p part (of the agent's own body, or empty) the proxy of @p link is
  // pushed: the margin, or where the body allows a contact, short of the allowed depth.
  double pushedWithin(const std::string& part, const std::string& link) const {
    const double allowed = part.empty() ? 0.0 : chain_.allowedContact(part, link);
    return allowed > 0 ? kSelfSpare - allowed : kAvoidanceMargin;
  }
  // A link of the chain, for the links two or more joints after it.
  struct MovingObstacle {
    std::size_t frame;
    std::shared_ptr<fcl::CollisionGeometry<double>> geometry;
    Pose offset;   // in the frame
    Vec3 centre;   // of its bounding sphere, in the frame
    double radius;
    std::string link;
  };
  const KinematicChain& chain_;
  std::vector<Obstacle> obstacles_;
  std::vector<MovingObstacle> moving_;
  std::vector<std::shared_ptr<fcl::CollisionGeometry<double>>> spheres_;
};

}  // namespace vantage::core

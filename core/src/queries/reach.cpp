// Reachability: the chains an agent reaches with, collision checks of a chain's posture, and
// the search for a collision-free posture with the end effector at the target (paper
// formula 4, with the GIK of Yoshida et al. as a bounded search).

#include <fcl/fcl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <random>

#include "queries/reach.hpp"

namespace vantage::core {
namespace {

constexpr double kAvoidanceMargin = 0.03;  // links closer than this to an obstacle are pushed away
constexpr int kRefineIterations = 80;      // of a collision-aware run from a colliding posture
constexpr double kOverlapSlack = 0.005;     // deeper than its start by this much, a tolerated overlap is a contact
constexpr double kSelfSpare = 0.01;         // a limb pressing on its own body is pushed back this short of its allowance

bool collide(const std::shared_ptr<fcl::CollisionGeometry<double>>& a, const Pose& pa,
             const std::shared_ptr<fcl::CollisionGeometry<double>>& b, const Pose& pb) {
  // The geometry form: a CollisionObject would write the shared geometry's bounding box.
  fcl::CollisionRequestd request;
  request.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::CollisionResultd result;
  return fcl::collide(a.get(), pa, b.get(), pb, request, result) > 0;
}

// The deepest contact between two geometries; 0 when they do not touch.
double contactDepth(const std::shared_ptr<fcl::CollisionGeometry<double>>& a, const Pose& pa,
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

double boxDistance(const sdk::Aabb& box, const Vec3& p) { return (p.cwiseMax(box.min).cwiseMin(box.max) - p).norm(); }

// FNV-1a: a seed for the random restarts that is the same on every platform.
std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  return h;
}

// Spheres over a link's geometry: its local box, its smallest extent the spheres' diameter,
// a grid of them along the two others (a flat torso gets a sheet, a cylinder a row).
void addProxies(KinematicChain& chain, std::size_t frame, const ChainGeometry& g) {
  const sdk::Aabb box = localBox(*g.shape);
  const Vec3 size = box.size();
  int thin = 0;
  size.minCoeff(&thin);
  const int a = (thin + 1) % 3, b = (thin + 2) % 3;
  const double radius = std::max(0.01, 0.5 * size[thin]);
  const int na = std::clamp(static_cast<int>(std::ceil(size[a] / (2 * radius))), 1, 4);
  const int nb = std::clamp(static_cast<int>(std::ceil(size[b] / (2 * radius))), 1, 4);
  // Wide enough to cover each cell's corners.
  const double cover = std::hypot(radius, std::max(0.0, 0.5 * size[a] / na - radius), std::max(0.0, 0.5 * size[b] / nb - radius));
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j) {
      Vec3 local = box.center();
      local[a] = box.min[a] + size[a] * (i + 0.5) / na;
      local[b] = box.min[b] + size[b] * (j + 0.5) / nb;
      chain.proxies.push_back({frame, g.offset * local, cover, g.link});
    }
}
}  // namespace

// One link's geometry placed at a posture of its chain.
struct ReachSearch::PlacedLink {
  std::shared_ptr<fcl::CollisionGeometry<double>> geometry;
  Pose pose;
  sdk::Aabb box;
  std::size_t frame;
  const std::string* link;
};

std::vector<ReachSearch::PlacedLink> ReachSearch::placedLinks(const Entity& agent, const KinematicChain& chain,
                                                        const Eigen::VectorXd& q) const {
  const ChainPosture posture = forward(chain, agent.pose, q);
  std::vector<PlacedLink> links;
  for (std::size_t i = 0; i < chain.joints.size(); ++i)
    for (const auto& g : chain.joints[i].geometry) {
      const Pose pose = posture.frames[i] * g.offset;
      links.push_back({shapes_.of(g.shape), pose, worldBox(*g.shape, localBox(*g.shape), pose), i, &g.link});
    }
  return links;
}

std::optional<double> ReachSearch::selfCollision(const Entity& agent, const KinematicChain& chain,
                                                 const std::vector<PlacedLink>& links, bool first) const {
  std::optional<double> deepest;
  // A contact the body allows up to a depth counts beyond it; any other counts at once.
  auto meet = [&](const PlacedLink& link, const std::string& part, const std::shared_ptr<fcl::CollisionGeometry<double>>& g,
                  const Pose& pose) {
    if (!collide(link.geometry, link.pose, g, pose)) return false;
    const double allowed = chain.allowedContact(*link.link, part);
    const double depth = (allowed > 0 || !first) ? contactDepth(link.geometry, link.pose, g, pose) : 0.0;
    if (allowed > 0 && depth <= allowed) return false;
    deepest = std::max(deepest.value_or(0.0), depth);
    return first;
  };
  // Links of the chain two or more joints apart (neighbours meet at their joint).
  for (std::size_t a = 0; a < links.size(); ++a)
    for (std::size_t b = a + 1; b < links.size(); ++b)
      if (links[b].frame >= links[a].frame + 2 && links[a].box.intersects(links[b].box) &&
          std::isfinite(chain.allowedContact(*links[a].link, *links[b].link)) &&
          meet(links[a], *links[b].link, links[b].geometry, links[b].pose))
        return deepest;
  // The parts of the body that stay put while the chain moves.
  if (agent.body && !chain.still_parts.empty())
    for (const auto& part : agent.body->collision_parts) {
      if (!chain.still_parts.count(part.name)) continue;
      const sdk::Aabb box = worldBox(*part.shape, part.local_box, part.pose);
      for (const auto& link : links)
        if (link.box.intersects(box) && meet(link, part.name, shapes_.of(part.shape), part.pose)) return deepest;
    }
  return deepest;
}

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

const std::vector<KinematicChain>& ReachSearch::chainsOf(const Entity& agent) const {
  std::string key;
  if (agent.kind == EntityKind::Human) {
    key = "human " + std::to_string(agent.agent.height) + (agent.agent.posture == sdk::Posture::Sitting ? " sitting" : "") +
          (person_model_ == PersonModel::RestContacts ? " rest contacts" : "");
  } else {
    key = "robot " + agent.id + " " + (agent.robot ? agent.robot->file() : "");
  }
  std::lock_guard lock(chains_mutex_);
  auto it = chains_.find(key);
  if (it != chains_.end()) return it->second;
  std::vector<KinematicChain> chains;
  if (agent.kind == EntityKind::Human) {
    chains = humanArms(agent.agent);
  } else if (agent.robot && agent.agent_spec) {
    for (const auto& ee : agent.agent_spec->end_effectors) chains.push_back(robotChain(*agent.robot, ee));
  }
  for (auto& chain : chains) {
    if (agent.kind == EntityKind::Human && person_model_ == PersonModel::RestContacts) {
      chain.allowed_contact.clear();
      chain.still_parts.clear();
      chain.postures.clear();
      chain.avoids_itself = false;
      chain.soft_contact = 0;
    }
    // A person's allowed contacts come from anatomy (humanArms); a robot's from its drawing.
    if (agent.kind != EntityKind::Human || person_model_ == PersonModel::RestContacts)
      for (const auto& pair : selfContacts(chain, comfortPosture(chain)))
        chain.allowed_contact[pair] = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < chain.joints.size(); ++i)
      for (const auto& g : chain.joints[i].geometry) addProxies(chain, i, g);
  }
  return chains_.emplace(key, std::move(chains)).first->second;
}

std::set<std::pair<std::string, std::string>> ReachSearch::selfContacts(const KinematicChain& chain,
                                                                    const Eigen::VectorXd& q) const {
  const ChainPosture posture = forward(chain, Pose::Identity(), q);
  std::set<std::pair<std::string, std::string>> out;
  for (std::size_t a = 0; a < chain.joints.size(); ++a)
    for (std::size_t b = a + 2; b < chain.joints.size(); ++b)
      for (const auto& ga : chain.joints[a].geometry)
        for (const auto& gb : chain.joints[b].geometry)
          if (collide(shapes_.of(ga.shape), posture.frames[a] * ga.offset, shapes_.of(gb.shape),
                      posture.frames[b] * gb.offset))
            out.emplace(ga.link, gb.link);
  return out;
}

ReachSearch::StartOverlaps ReachSearch::startOverlaps(const Entity& agent, const KinematicChain& chain,
                                                      const Eigen::VectorXd& q) const {
  StartOverlaps out;
  const std::vector<PlacedLink> links = placedLinks(agent, chain, q);
  for (const auto& [id, e] : scene_.all()) {
    if (id == agent.id || e.movable || sdk::isAgent(e.kind)) continue;
    const EntityId& entity = id;  // a structured binding is not captured by a lambda in C++17
    forEachCollisionShape(e, [&](const auto& geometry, const Pose& pose, const sdk::Aabb& box) {
      // A touching contact (depth 0: a torso against the table's edge) is kept too.
      for (const auto& link : links)
        if (link.box.intersects(box) && collide(link.geometry, link.pose, geometry, pose)) {
          double& kept = out[{entity, *link.link}];
          kept = std::max(kept, contactDepth(link.geometry, link.pose, geometry, pose));
        }
      return false;
    });
  }
  return out;
}

std::vector<EntityId> ReachSearch::collisions(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                                           const EntityId& target, const StartOverlaps* tolerated) const {
  const std::vector<PlacedLink> links = placedLinks(agent, chain, q);
  std::set<EntityId> blockers;
  const Vec3 tip = forward(chain, agent.pose, q).tip.translation();
  sdk::Aabb arm = links.empty() ? sdk::Aabb{tip, tip} : links.front().box;
  for (const auto& link : links) arm = {arm.min.cwiseMin(link.box.min), arm.max.cwiseMax(link.box.max)};
  // The environment: objects and furniture but the target, and other agents' bodies.
  for (const auto& [id, e] : scene_.all()) {
    if (id == agent.id || id == target) continue;
    if (!e.world_box.intersects(arm)) continue;  // nowhere near the posture's links
    bool hit = false;
    const EntityId& entity = id;  // structured bindings are not captured by a lambda in C++17
    const bool furniture = !e.movable && !sdk::isAgent(e.kind);
    forEachCollisionShape(e, [&](const auto& geometry, const Pose& pose, const sdk::Aabb& box) {
      for (const auto& link : links) {
        if (!link.box.intersects(box) || !collide(link.geometry, link.pose, geometry, pose)) continue;
        // How deep the contact may go: the flesh resting on furniture (an object pressed on
        // would move), and no deeper than the body already was before reaching.
        double allowed = furniture ? chain.soft_contact : 0.0;
        if (tolerated)
          if (auto t = tolerated->find({entity, *link.link}); t != tolerated->end())
            allowed = std::max(allowed, t->second + kOverlapSlack);
        if (allowed > 0 && contactDepth(link.geometry, link.pose, geometry, pose) <= allowed) continue;
        return hit = true;
      }
      return false;
    });
    if (hit) blockers.insert(id);
  }
  // The agent's own body, where its anatomy (or a robot's rest contacts) does not allow it.
  if (selfCollision(agent, chain, links, true)) blockers.insert(agent.id);
  return {blockers.begin(), blockers.end()};
}

double ReachSearch::penetration(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                             const std::vector<EntityId>& blockers) const {
  const std::vector<PlacedLink> links = placedLinks(agent, chain, q);
  double depth = 0;
  for (const auto& id : blockers) {
    if (id == agent.id) {
      depth = std::max(depth, selfCollision(agent, chain, links, false).value_or(0.0));
      continue;
    }
    forEachCollisionShape(scene_.entity(id), [&](const auto& geometry, const Pose& pose, const sdk::Aabb& box) {
      for (const auto& link : links)
        if (link.box.intersects(box)) depth = std::max(depth, contactDepth(link.geometry, link.pose, geometry, pose));
      return false;
    });
  }
  return depth;
}

void ReachSearch::forgetWarmStartsOfGone() {
  std::lock_guard lock(warm_mutex_);
  for (auto it = warm_starts_.begin(); it != warm_starts_.end();) {
    const auto& [agent, target, ee] = it->first;
    if (!scene_.contains(agent) || !scene_.contains(target)) it = warm_starts_.erase(it);
    else ++it;
  }
}

sdk::Reach ReachSearch::reach(const EntityId& agent_id, const EntityId& target, const sdk::ReachOptions& options) const {
  const Entity& agent = scene_.entity(agent_id);
  if (!sdk::isAgent(agent.kind)) throw std::out_of_range("'" + agent_id + "' is not an agent: it cannot reach");
  if (!(options.tolerance > 0) || !std::isfinite(options.tolerance))
    throw std::invalid_argument("reach: the tolerance must be a positive number of metres");
  if (options.max_solves < 1) throw std::invalid_argument("reach: the budget must allow at least one IK run");
  (void)scene_.pose(agent_id);  // the reads, for dependency audits
  (void)scene_.shape(agent_id);
  const Vec3 goal = scene_.box(target).center();
  const double tolerance = options.tolerance;
  const IkGoal region{goal, tolerance};

  sdk::Reach best;
  best.distance = std::numeric_limits<double>::infinity();
  const auto& chains = chainsOf(agent);

  // The chains that may get there, the nearest first; the others give false- at once.
  std::vector<const KinematicChain*> candidates;
  for (const auto& chain : chains) {
    const double beyond = std::max((goal - (agent.pose * chain.root).translation()).norm() - chain.reach,
                                   (goal - agent.pose * chain.anchor).norm() - chain.anchor_reach);
    if (beyond > tolerance) {
      if (beyond < best.distance) {
        best.distance = beyond;  // the chain stretched straight towards it gets this close
        best.end_effector = chain.end_effector;
      }
    } else {
      candidates.push_back(&chain);
    }
  }
  if (candidates.empty()) return best;
  std::stable_sort(candidates.begin(), candidates.end(), [&](const KinematicChain* a, const KinematicChain* b) {
    return (goal - agent.pose * a->anchor).squaredNorm() < (goal - agent.pose * b->anchor).squaredNorm();
  });

  best.solved = true;
  struct Colliding {
    const KinematicChain* chain = nullptr;
    Eigen::VectorXd q;
    std::vector<EntityId> blockers;
    double depth = std::numeric_limits<double>::infinity();
    double distance = 0;
  } least;
  int used = 0;
  auto finish = [&](sdk::Reach r, const KinematicChain& chain, const Eigen::VectorXd& q) {
    r.solved = true;
    r.solves = used;
    r.end_effector = chain.end_effector;
    for (const auto& j : chain.joints) r.joints.push_back(j.name);
    r.posture.assign(q.data(), q.data() + q.size());
    r.end_effector_pose = forward(chain, agent.pose, q).tip;
    std::lock_guard lock(warm_mutex_);
    warm_starts_[{agent_id, target, chain.end_effector}] = q;
    return r;
  };
  auto timed = [&](const KinematicChain& chain, const Eigen::VectorXd& seed, const IkGoal& g, const Avoidance* avoid,
                   int iterations, const Eigen::VectorXd* preferred = nullptr) {
    const auto started = std::chrono::steady_clock::now();
    IkSolution s = solveIk(chain, agent.pose, g, seed, avoid, iterations, preferred);
    ik_nanoseconds_ += static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - started).count());
    ++ik_solves_;
    ++used;
    return s;
  };

  // Furniture the body already overlaps before reaching: within the tolerance, said and not
  // counted; beyond it, the chain is not searched and the answer says why.
  std::map<EntityId, double> tolerated_overlaps;
  std::optional<std::pair<EntityId, double>> inside;
  auto noteOverlaps = [&](sdk::Reach& r) {
    for (const auto& [id, depth] : tolerated_overlaps)
      if (depth > 0) r.start_overlaps.push_back({id, depth});  // a touch is not an overlap
  };
  // Each chain's search, set up once: its start overlaps, its obstacle field, its seeds.
  struct Seed {
    Eigen::VectorXd q;
    bool aware = false;  // run collision-aware from the start: the arm comes in over what the
                         // target stands on instead of through it
    bool keep = false;   // pull towards the seed itself, not the comfortable posture
  };
  struct ChainRun {
    const KinematicChain* chain = nullptr;
    StartOverlaps overlaps;
    std::unique_ptr<ObstacleField> field;
    Eigen::VectorXd comfort;
    std::vector<Seed> seeds;     // the fixed seeds not yet tried, in order
    std::vector<Vec3> approaches;  // points before the target on its free sides, not yet tried
    std::mt19937_64 rng;
  };
  std::vector<ChainRun> runs;
  int warm_solves = 0;  // warm starts tried, beyond the budget
  for (const KinematicChain* chain : candidates) {
    const auto n = static_cast<Eigen::Index>(chain->joints.size());
    // The body as perceived, before it moves: every joint at its zero (arms hanging, torso
    // upright), within its limits.
    Eigen::VectorXd rest(n);
    for (Eigen::Index i = 0; i < n; ++i)
      rest[i] = std::clamp(0.0, chain->joints[static_cast<std::size_t>(i)].lower, chain->joints[static_cast<std::size_t>(i)].upper);
    StartOverlaps overlaps = startOverlaps(agent, *chain, rest);
    bool too_deep = false;
    for (const auto& [key, depth] : overlaps) {
      if (depth > options.start_overlap) {
        if (!inside || depth > inside->second) inside = std::pair(key.first, depth);
        too_deep = true;
      } else {
        tolerated_overlaps[key.first] = std::max(tolerated_overlaps[key.first], depth);
      }
    }
    if (too_deep) continue;
    ChainRun run;
    run.chain = chain;
    run.field = std::make_unique<ObstacleField>(*this, agent, *chain, target, overlaps);
    run.overlaps = std::move(overlaps);
    run.comfort = comfortPosture(*chain);
    // Seeds, in order: the last answer's posture (tried on top of the budget: a warm start
    // never leaves a cold seed untried), the comfortable one, the chain's reaching postures,
    // then approaches from the free sides (a run to a point before the target first).
    {
      std::lock_guard lock(warm_mutex_);
      if (auto it = warm_starts_.find({agent_id, target, chain->end_effector}); it != warm_starts_.end() &&
                                                                                it->second.size() == n) {
        run.seeds.push_back({it->second, false});
        ++warm_solves;
      }
    }
    run.seeds.push_back({run.comfort, false});
    for (const auto& q : chain->postures)
      if (q.size() == n) run.seeds.push_back({q, false, true});
    Vec3 toward = (agent.pose * chain->root).translation() - goal;
    toward.z() = 0;
    toward = toward.norm() > 1e-6 ? Vec3(toward.normalized()) : Vec3::UnitX();
    const Vec3 side = Vec3::UnitZ().cross(toward);
    for (const Vec3& d : std::vector<Vec3>{(Vec3::UnitZ() + toward).normalized(), Vec3::UnitZ(), toward, side, -side}) {
      const Vec3 before = goal + d * (tolerance + 0.15);
      if (!run.field->blocked(before)) run.approaches.push_back(before);
    }
    // The random restarts depend on the chain alone, never on what the entities are called.
    run.rng.seed(fnv1a(chain->end_effector));
    runs.push_back(std::move(run));
  }
  const int budget = options.max_solves + warm_solves;

  // One seed of one chain: the run from it, and a collision-aware run from where it ends if
  // that posture is within the tolerance but meets the environment, or a person's own body
  // (a robot's posture that folds into itself alone is left for the next seed).
  auto attempt = [&](ChainRun& run, const Seed& seed) -> std::optional<sdk::Reach> {
    const KinematicChain& chain = *run.chain;
    const ObstacleField& field = *run.field;
    bool meets_environment = false, folds = false;
    auto consider = [&](const IkSolution& s) -> std::optional<sdk::Reach> {
      meets_environment = folds = false;
      const double distance = (forward(chain, agent.pose, s.q).tip.translation() - goal).norm();
      if (s.error > 0) {  // not within the tolerance
        if (!least.chain && distance < best.distance) {
          best.distance = distance;
          best.end_effector = chain.end_effector;
        }
        return std::nullopt;
      }
      std::vector<EntityId> blockers = collisions(agent, chain, s.q, target, &run.overlaps);
      meets_environment = std::any_of(blockers.begin(), blockers.end(), [&](const EntityId& b) { return b != agent.id; });
      folds = std::count(blockers.begin(), blockers.end(), agent.id) > 0;
      if (blockers.empty()) {
        sdk::Reach r;
        r.status = sdk::Reach::Status::Reachable;
        r.distance = distance;
        noteOverlaps(r);
        return finish(r, chain, s.q);
      }
      // The least-penetrating posture explains the false+; a posture that only meets the
      // environment explains it better than one that also folds into the agent itself.
      const double depth = penetration(agent, chain, s.q, blockers);
      const bool least_folded = least.chain && std::count(least.blockers.begin(), least.blockers.end(), agent.id) > 0;
      if (!least.chain || std::tuple(folds, depth, blockers.size()) < std::tuple(least_folded, least.depth, least.blockers.size()))
        least = {&chain, s.q, std::move(blockers), depth, distance};
      return std::nullopt;
    };
    const bool aware = seed.aware && !field.empty();
    const Eigen::VectorXd* preferred = seed.keep ? &seed.q : nullptr;
    const IkSolution s = timed(chain, seed.q, region, aware ? &field : nullptr, 150, preferred);
    if (auto r = consider(s)) return r;
    if (s.error == 0 && (meets_environment || (folds && chain.avoids_itself)) && !field.empty() && used < budget)
      return consider(timed(chain, s.q, region, &field, kRefineIterations, preferred));
    return std::nullopt;
  };

  // The chains take turns, one seed each: first their fixed seeds and approaches, then
  // random restarts, until the budget is spent. No hand waits for the other to give up.
  for (bool fixed_left = true; fixed_left && used < budget;) {
    fixed_left = false;
    for (auto& run : runs) {
      if (used >= budget) break;
      std::optional<Seed> seed;
      if (!run.seeds.empty()) {
        seed = std::move(run.seeds.front());
        run.seeds.erase(run.seeds.begin());
      } else if (!run.approaches.empty()) {
        const Vec3 before = run.approaches.front();
        run.approaches.erase(run.approaches.begin());
        seed = Seed{timed(*run.chain, run.comfort, IkGoal{before, 0.5 * tolerance}, nullptr, 150).q, true};
        if (used >= budget) break;
      } else {
        continue;
      }
      fixed_left = true;
      if (auto r = attempt(run, *seed)) return *r;
    }
  }
  while (used < budget && !runs.empty())
    for (auto& run : runs) {
      if (used >= budget) break;
      if (auto r = attempt(run, Seed{randomPosture(*run.chain, run.rng), false})) return *r;
    }

  if (least.chain) {
    sdk::Reach r;
    r.status = sdk::Reach::Status::InCollision;
    r.distance = least.distance;
    r.blockers = least.blockers;
    r.depth = least.depth;
    noteOverlaps(r);
    return finish(r, *least.chain, least.q);
  }
  if (inside) {
    // No chain could be searched: the body is in the furniture before it moves.
    sdk::Reach r;
    r.status = sdk::Reach::Status::InCollision;
    r.solved = true;
    r.solves = used;
    r.distance = (goal - agent.pose.translation()).norm();
    r.blockers = {inside->first};
    r.depth = inside->second;
    r.reason = "agent inside " + inside->first;
    noteOverlaps(r);
    return r;
  }
  best.status = sdk::Reach::Status::TooFar;
  best.solves = used;
  {
    std::lock_guard lock(warm_mutex_);
    for (const auto* chain : candidates) warm_starts_.erase({agent_id, target, chain->end_effector});
  }
  if (!std::isfinite(best.distance)) best.distance = (goal - agent.pose.translation()).norm();
  return best;
}

}  // namespace vantage::core

// Reachability: the chains an agent reaches with, collision checks of a chain's posture, and
// the search for a collision-free posture with the end effector at the target (paper
// formula 4, with the GIK of Yoshida et al. as a bounded search).

#include <fcl/fcl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include "queries/reach.hpp"

namespace vantage::core {
namespace {

constexpr double kAvoidanceMargin = 0.03;  // links closer than this to an obstacle are pushed away
constexpr int kRefineIterations = 80;      // of a collision-aware run from a colliding posture
constexpr double kOverlapSlack = 0.005;     // deeper than its start by this much, a tolerated overlap is a contact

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
      chain.proxies.push_back({frame, g.offset * local, cover});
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

namespace {
// Two links of one chain that can collide with each other: two or more joints apart, not
// touching at rest, their boxes overlapping.
bool selfPair(const KinematicChain& chain, const ReachSearch::PlacedLink& a, const ReachSearch::PlacedLink& b) {
  return b.frame >= a.frame + 2 && a.box.intersects(b.box) && !chain.touching_at_rest.count({*a.link, *b.link});
}
}  // namespace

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
        obstacles_.push_back({std::move(shape), pose, box, spared});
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
  }

  bool empty() const { return obstacles_.empty(); }

  void pushes(const Pose* frames, std::size_t count, std::vector<Push>& out) const override {
    out.clear();
    for (std::size_t k = 0; k < chain_.proxies.size(); ++k) {
      const auto& proxy = chain_.proxies[k];
      if (proxy.frame >= count) continue;
      const Vec3 centre = frames[proxy.frame] * proxy.centre;
      for (const auto& o : obstacles_) {
        if (o.spared.count(proxy.frame) || boxDistance(o.box, centre) > proxy.radius + kAvoidanceMargin) continue;
        Pose at = Pose::Identity();
        at.translation() = centre;
        // Apart: the distance and nearest points (closed form for primitives). Touching or
        // penetrating: the contact's depth and normal, so the push grows with the depth.
        fcl::DistanceRequestd request(true);
        request.gjk_solver_type = fcl::GST_LIBCCD;
        fcl::DistanceResultd result;
        fcl::distance(spheres_[k].get(), at, o.geometry.get(), o.pose, request, result);
        double d = result.min_distance;
        Vec3 direction = result.nearest_points[0] - result.nearest_points[1];
        if (!(d > 1e-6)) {
          fcl::CollisionRequestd contact_request(4, true);
          contact_request.gjk_solver_type = fcl::GST_LIBCCD;
          fcl::CollisionResultd contact;
          fcl::collide(spheres_[k].get(), at, o.geometry.get(), o.pose, contact_request, contact);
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
        if (!std::isfinite(d) || d >= kAvoidanceMargin) continue;
        if (!direction.allFinite() || direction.norm() < 1e-9) direction = centre - o.box.center();
        if (direction.norm() < 1e-9) direction = Vec3::UnitZ();
        out.push_back({proxy.frame, centre, direction.normalized(), kAvoidanceMargin - d});
      }
    }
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
  };
  const KinematicChain& chain_;
  std::vector<Obstacle> obstacles_;
  std::vector<std::shared_ptr<fcl::CollisionGeometry<double>>> spheres_;
};

const std::vector<KinematicChain>& ReachSearch::chainsOf(const Entity& agent) const {
  std::string key;
  if (agent.kind == EntityKind::Human) {
    key = "human " + std::to_string(agent.agent.height) + (agent.agent.posture == sdk::Posture::Sitting ? " sitting" : "");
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
    for (const auto& pair : selfContacts(chain, comfortPosture(chain))) chain.touching_at_rest.insert(pair);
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
      for (const auto& link : links)
        if (link.box.intersects(box))
          if (const double d = contactDepth(link.geometry, link.pose, geometry, pose); d > 0) {
            double& kept = out[{entity, *link.link}];
            kept = std::max(kept, d);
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
    const EntityId& entity = id;  // a structured binding is not captured by a lambda in C++17
    forEachCollisionShape(e, [&](const auto& geometry, const Pose& pose, const sdk::Aabb& box) {
      for (const auto& link : links) {
        if (!link.box.intersects(box) || !collide(link.geometry, link.pose, geometry, pose)) continue;
        if (tolerated)
          if (auto t = tolerated->find({entity, *link.link}); t != tolerated->end() &&
                                                           contactDepth(link.geometry, link.pose, geometry, pose) <= t->second + kOverlapSlack)
            continue;  // no deeper than the body already was before reaching
        return hit = true;
      }
      return false;
    });
    if (hit) blockers.insert(id);
  }
  // Self-collision between links that are not neighbours in the chain.
  for (std::size_t a = 0; a < links.size() && !blockers.count(agent.id); ++a)
    for (std::size_t b = a + 1; b < links.size(); ++b)
      if (selfPair(chain, links[a], links[b]) &&
          collide(links[a].geometry, links[a].pose, links[b].geometry, links[b].pose)) {
        blockers.insert(agent.id);
        break;
      }
  return {blockers.begin(), blockers.end()};
}

double ReachSearch::penetration(const Entity& agent, const KinematicChain& chain, const Eigen::VectorXd& q,
                             const std::vector<EntityId>& blockers) const {
  const std::vector<PlacedLink> links = placedLinks(agent, chain, q);
  double depth = 0;
  for (const auto& id : blockers) {
    if (id == agent.id) {
      for (std::size_t a = 0; a < links.size(); ++a)
        for (std::size_t b = a + 1; b < links.size(); ++b)
          if (selfPair(chain, links[a], links[b]))
            depth = std::max(depth, contactDepth(links[a].geometry, links[a].pose, links[b].geometry, links[b].pose));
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
    const double beyond = (goal - (agent.pose * chain.root).translation()).norm() - chain.reach;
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
    return (goal - (agent.pose * a->root).translation()).squaredNorm() <
           (goal - (agent.pose * b->root).translation()).squaredNorm();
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
                   int iterations) {
    const auto started = std::chrono::steady_clock::now();
    IkSolution s = solveIk(chain, agent.pose, g, seed, avoid, iterations);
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
    for (const auto& [id, depth] : tolerated_overlaps) r.start_overlaps.push_back({id, depth});
  };
  int warm_solves = 0;  // warm starts tried, beyond the budget
  for (std::size_t c = 0; c < candidates.size() && used < options.max_solves + warm_solves; ++c) {
    const KinematicChain& chain = *candidates[c];
    // Each chain left gets an equal share of what remains of the budget: every hand is tried.
    const int share = (options.max_solves + warm_solves - used + static_cast<int>(candidates.size() - c) - 1) /
                      static_cast<int>(candidates.size() - c);
    const int limit = used + share;
    const auto n = static_cast<Eigen::Index>(chain.joints.size());
    const Eigen::VectorXd comfort = comfortPosture(chain);
    // The body as perceived, before it moves: every joint at its zero (arms hanging, torso
    // upright), within its limits.
    Eigen::VectorXd rest(n);
    for (Eigen::Index i = 0; i < n; ++i)
      rest[i] = std::clamp(0.0, chain.joints[static_cast<std::size_t>(i)].lower, chain.joints[static_cast<std::size_t>(i)].upper);
    const StartOverlaps overlaps = startOverlaps(agent, chain, rest);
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
    const ObstacleField field(*this, agent, chain, target, overlaps);

    // Seeds, in order: the last answer's posture, the comfortable one, approaches from the
    // free sides (a run to a point beyond the target first), then random postures. The last
    // answer's is tried on top of the chain's share: a warm start never leaves a cold seed
    // untried.
    std::vector<Eigen::VectorXd> seeds;
    int warm = 0;
    {
      std::lock_guard lock(warm_mutex_);
      if (auto it = warm_starts_.find({agent_id, target, chain.end_effector}); it != warm_starts_.end() &&
                                                                               it->second.size() == n) {
        seeds.push_back(it->second);
        warm = 1;
      }
    }
    seeds.push_back(comfort);
    const Vec3 root = (agent.pose * chain.root).translation();
    Vec3 toward = root - goal;
    toward.z() = 0;
    toward = toward.norm() > 1e-6 ? Vec3(toward.normalized()) : Vec3::UnitX();
    const Vec3 side = Vec3::UnitZ().cross(toward);
    const std::vector<Vec3> approaches{(Vec3::UnitZ() + toward).normalized(), Vec3::UnitZ(), toward, side, -side};
    std::size_t next_approach = 0;
    // The random restarts depend on the chain alone, never on what the entities are called.
    std::mt19937_64 rng(fnv1a(chain.end_effector));

    auto nextSeed = [&]() -> std::optional<Eigen::VectorXd> {
      if (!seeds.empty()) {
        Eigen::VectorXd s = seeds.front();
        seeds.erase(seeds.begin());
        return s;
      }
      while (next_approach < approaches.size()) {
        const Vec3 before = goal + approaches[next_approach++] * (tolerance + 0.15);
        if (field.blocked(before)) continue;
        return timed(chain, comfort, IkGoal{before, 0.5 * tolerance}, nullptr, 150).q;
      }
      return randomPosture(chain, rng);
    };

    bool meets_environment = false;  // the last posture considered collides with more than the agent
    auto consider = [&](const IkSolution& s) -> std::optional<sdk::Reach> {
      meets_environment = false;
      const double distance = (forward(chain, agent.pose, s.q).tip.translation() - goal).norm();
      if (s.error > 0) {  // not within the tolerance
        if (!least.chain && distance < best.distance) {
          best.distance = distance;
          best.end_effector = chain.end_effector;
        }
        return std::nullopt;
      }
      std::vector<EntityId> blockers = collisions(agent, chain, s.q, target, &overlaps);
      meets_environment = std::any_of(blockers.begin(), blockers.end(), [&](const EntityId& b) { return b != agent.id; });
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
      const bool folded = std::count(blockers.begin(), blockers.end(), agent.id) > 0;
      const bool least_folded = least.chain && std::count(least.blockers.begin(), least.blockers.end(), agent.id) > 0;
      if (!least.chain || std::tuple(folded, depth, blockers.size()) < std::tuple(least_folded, least.depth, least.blockers.size()))
        least = {&chain, s.q, std::move(blockers), depth, distance};
      return std::nullopt;
    };

    warm_solves += warm;
    const int chain_limit = limit + warm;
    while (used < chain_limit) {
      const auto seed = nextSeed();
      if (!seed || used >= chain_limit) break;
      const IkSolution s = timed(chain, *seed, region, nullptr, 150);
      if (auto r = consider(s)) return *r;
      // Within the tolerance but meeting the environment: a collision-aware run from there
      // (the field pushes away from obstacles, not from the agent's own body: a posture that
      // folds into itself alone is left for the next seed).
      if (s.error == 0 && meets_environment && !field.empty() && used < chain_limit) {
        if (auto r = consider(timed(chain, s.q, region, &field, kRefineIterations))) return *r;
      }
    }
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

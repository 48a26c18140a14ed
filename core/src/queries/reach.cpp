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

#include "queries/reach_parts.hpp"

namespace vantage::core {

namespace {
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

}  // namespace vantage::core

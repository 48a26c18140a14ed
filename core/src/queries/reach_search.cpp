// The search for a collision-free posture with the end effector at the target: chains
// taking turns seed by seed (warm starts, comfort, postures, approaches, random restarts),
// each solve checked against the obstacle field, within the query's budget.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>

#include "queries/reach_parts.hpp"

namespace vantage::core {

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

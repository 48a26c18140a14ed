#include "support/reach_truth.hpp"

#include <chrono>
#include <cmath>

#include "queries/geometry.hpp"

namespace vantage::core::reach_truth {
Entity box(const std::string& id, const Vec3& size, const Vec3& centre, bool movable) {
  Entity e;
  e.id = id;
  e.shape = sdk::BoxShape{size};
  e.pose.translation() = centre;
  e.movable = movable;
  return e;
}

Entity human(const std::string& id, double height, bool sitting) {
  Entity h;
  h.id = id;
  h.kind = EntityKind::Human;
  h.agent.height = height;
  h.agent.posture = sitting ? sdk::Posture::Sitting : sdk::Posture::Standing;
  return h;
}

Entity panda(const std::string& id, const std::shared_ptr<const RobotModel>& model, const Vec3& base) {
  Entity r;
  r.id = id;
  r.kind = EntityKind::Robot;
  AgentSpec spec;
  spec.id = id;
  spec.kind = EntityKind::Robot;
  spec.urdf = model->file();
  spec.end_effectors = {"panda_link8"};
  r.agent_spec = spec;
  r.robot = model;
  r.pose.translation() = base;
  return r;
}

namespace {

constexpr double kTableThickness = 0.05;
constexpr double kTargetSize = 0.04;

// The agent and its table: a fresh scene for each case.
struct Setup {
  Scene scene;
  Geometry geometry{scene};
  double table_top = 0;
  EntityId agent;
};

void build(Setup& s, const Family& f, const std::shared_ptr<const RobotModel>& model) {
  if (f.human) {
    s.scene.add(human("HUMAN", f.height, f.sitting));
    s.agent = "HUMAN";
    // A table in front, at a sitting or a standing person's working height, its near edge
    // where a person stands or sits at a table.
    s.table_top = f.sitting ? 0.40 * f.height : 0.52 * f.height;
    const double near_edge = f.sitting ? 0.12 * f.height : 0.14 * f.height;
    s.scene.add(box("TABLE", {1.0, 1.6, kTableThickness}, {near_edge + 0.5, 0, s.table_top - 0.5 * kTableThickness}, false));
  } else {
    const double base = 0.75;
    s.scene.add(panda("PANDA", model, {0, 0, base}));
    s.agent = "PANDA";
    s.scene.add(box("PEDESTAL", {0.25, 0.25, base}, {0, 0, 0.5 * base}, false));
    s.table_top = base - f.table_drop;
    s.scene.add(box("TABLE", {0.9, 1.4, kTableThickness}, {0.6, 0, s.table_top - 0.5 * kTableThickness}, false));
  }
}

double uniform(std::mt19937_64& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

// A random collision-free posture of one of the agent's chains with its tip above the
// table; false when none turns up in a bounded number of draws.
bool samplePosture(Setup& s, std::mt19937_64& rng, const KinematicChain*& chain, Eigen::VectorXd& q,
                   double clearance = kTargetSize) {
  const Entity& agent = s.scene.entity(s.agent);
  const auto& chains = s.geometry.chainsOf(agent);
  for (int attempt = 0; attempt < 2000; ++attempt) {
    chain = &chains[std::uniform_int_distribution<std::size_t>(0, chains.size() - 1)(rng)];
    q = randomPosture(*chain, rng);
    const Vec3 tip = forward(*chain, agent.pose, q).tip.translation();
    if (tip.z() < s.table_top + clearance) continue;
    if (s.geometry.collisions(agent, *chain, q, "").empty()) return true;
  }
  return false;
}

}  // namespace

const char* toString(Expected e) {
  switch (e) {
    case Expected::Reachable: return "true";
    case Expected::Sealed: return "false+";
    case Expected::TooFar: return "false-";
  }
  return "?";
}

std::vector<Family> standardFamilies() {
  std::vector<Family> out;
  for (const double drop : {0.0, 0.2, 0.4}) {
    Family f;
    f.name = "panda, table " + std::to_string(static_cast<int>(std::lround(drop * 100))) + " cm below its base";
    f.table_drop = drop;
    out.push_back(f);
  }
  for (const double height : {1.6, 1.9})
    for (const bool sitting : {false, true}) {
      Family f;
      f.human = true;
      f.height = height;
      f.sitting = sitting;
      f.name = "human " + std::to_string(height).substr(0, 4) + " m " + (sitting ? "sitting" : "standing");
      out.push_back(f);
    }
  return out;
}

std::vector<Outcome> run(const Family& family, const Options& options) {
  std::mt19937_64 rng(options.seed * 7919 + std::hash<std::string>{}(family.name) % 1000003);
  std::vector<Outcome> out;
  // Loaded once: the model (and its meshes) is shared by every case's scene.
  const auto model = family.human ? nullptr : RobotModel::load(options.panda_urdf);
  auto answer = [&](Setup& s, Expected expected) {
    Outcome o;
    o.family = family.name;
    o.expected = expected;
    s.geometry.sync();
    const auto started = std::chrono::steady_clock::now();
    o.answer = s.geometry.reach(s.agent, "TARGET", options.reach);
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    out.push_back(std::move(o));
  };
  for (int k = 0; k < options.cases; ++k) {
    // Reachable: the target at the sampled posture's end effector, clutter that misses it.
    {
      Setup s;
      build(s, family, model);
      const KinematicChain* chain = nullptr;
      Eigen::VectorXd q;
      if (samplePosture(s, rng, chain, q)) {
        const Entity& agent = s.scene.entity(s.agent);
        const Vec3 tip = forward(*chain, agent.pose, q).tip.translation();
        s.scene.add(box("TARGET", Vec3::Constant(kTargetSize), tip));
        const Vec3 root = (agent.pose * chain->root).translation();
        const sdk::Aabb keep_clear = s.scene.entity("TARGET").world_box.expanded(0.01);
        for (int c = 0; c < options.clutter; ++c) {
          const Vec3 size(uniform(rng, 0.04, 0.25), uniform(rng, 0.04, 0.25), uniform(rng, 0.04, 0.3));
          const Vec3 centre(root.x() + uniform(rng, -chain->reach, chain->reach),
                            root.y() + uniform(rng, -chain->reach, chain->reach), s.table_top + 0.5 * size.z());
          const std::string id = "CLUTTER_" + std::to_string(c);
          s.scene.add(box(id, size, centre));
          if (s.scene.entity(id).world_box.intersects(keep_clear) ||
              !s.geometry.collisions(s.scene.entity(s.agent), *chain, q, "TARGET").empty())
            s.scene.remove(id);
        }
        answer(s, Expected::Reachable);
      }
    }
    // Sealed: a closed box around a target in reach.
    {
      Setup s;
      build(s, family, model);
      const KinematicChain* chain = nullptr;
      Eigen::VectorXd q;
      const double half = 0.16, wall = 0.01;
      if (samplePosture(s, rng, chain, q, half + wall)) {
        const Entity& agent = s.scene.entity(s.agent);
        const Vec3 centre = forward(*chain, agent.pose, q).tip.translation();
        s.scene.add(box("TARGET", Vec3::Constant(kTargetSize), centre));
        for (int axis = 0; axis < 3; ++axis)
          for (const int sign : {-1, 1}) {
            Vec3 size = Vec3::Constant(2 * half + 2 * wall);
            size[axis] = wall;
            Vec3 c = centre;
            c[axis] += sign * (half + 0.5 * wall);
            s.scene.add(box("CRATE_" + std::to_string(axis) + (sign > 0 ? "+" : "-"), size, c));
          }
        answer(s, Expected::Sealed);
      }
    }
    // Too far: beyond every chain's reach, above the table.
    {
      Setup s;
      build(s, family, model);
      const Entity& agent = s.scene.entity(s.agent);
      const auto& chains = s.geometry.chainsOf(agent);
      double farthest = 0;
      Vec3 centre = Vec3::Zero();
      for (const auto& chain : chains) {
        farthest = std::max(farthest, chain.reach);
        centre += (agent.pose * chain.root).translation() / static_cast<double>(chains.size());
      }
      const double yaw = uniform(rng, -M_PI / 2, M_PI / 2), pitch = uniform(rng, 0, M_PI / 3);
      const Vec3 direction(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch));
      s.scene.add(box("TARGET", Vec3::Constant(kTargetSize), centre + direction * (farthest + uniform(rng, 0.1, 0.5))));
      answer(s, Expected::TooFar);
    }
  }
  return out;
}

Summary summarize(const std::vector<Outcome>& outcomes) {
  Summary s;
  for (const auto& o : outcomes) {
    const auto status = o.answer.status;
    switch (o.expected) {
      case Expected::Reachable:
        ++s.free_cases;
        s.free_true += status == sdk::Reach::Status::Reachable;
        break;
      case Expected::Sealed:
        ++s.sealed_cases;
        s.sealed_true += status == sdk::Reach::Status::Reachable;
        s.sealed_false_plus += status == sdk::Reach::Status::InCollision;
        break;
      case Expected::TooFar:
        ++s.far_cases;
        s.far_false_minus += status == sdk::Reach::Status::TooFar;
        break;
    }
  }
  return s;
}

}  // namespace vantage::core::reach_truth

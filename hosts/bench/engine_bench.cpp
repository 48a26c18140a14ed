#include "engine_bench.hpp"

#include <cmath>
#include <iostream>
#include <random>

#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::bench {

using vantage::sdk::testing::poseAt;

std::optional<double> g_kept_views_mib;
std::optional<double> g_refine_within;

namespace {

struct VisibleView {
  double ratio = 0, in_field = 0;
  bool visible = false;
};

double number(const vantage::sdk::Measurement& m, const std::string& key) {
  for (const auto& [k, v] : m)
    if (k == key) return std::get<double>(v);
  return 0;
}

std::map<std::string, VisibleView> visibleViews(const std::vector<vantage::sdk::Fact>& facts) {
  std::map<std::string, VisibleView> out;
  for (const auto& f : facts)
    if (f.predicate == "isVisible")
      out[f.subject + " by " + f.model] = {number(f.measurement, "ratio"), number(f.measurement, "in_field"), f.object == "true"};
  return out;
}

}  // namespace


// A deployment with the named relations switched off.
vantage::Deployment without(const std::vector<std::string>& relations) {
  vantage::Deployment d;
  d.kept_views_mib = g_kept_views_mib;
  for (const auto& name : relations) {
    vantage::RelationSetting off;
    off.name = name;
    off.enabled = false;
    d.relations[name] = off;
  }
  return d;
}
vantage::Deployment withoutReachability() { return without({"reachable"}); }
// Only the perspective relations (sees, looksAt, pointsAt): where the rays are.
vantage::Deployment perspectiveOnly() { return without({"reachable", "isOn", "isIn", "isNextTo", "isLocatedAt"}); }

std::unique_ptr<vantage::Engine> makeEngine(const BuiltScene& s, const vantage::EngineOptions& options,
                                            const vantage::Deployment& d) {
  auto e = std::make_unique<vantage::Engine>(d, options);
  for (const auto& a : s.agents) e->addAgent(a);
  for (const auto& o : s.furniture) e->addObject(o);
  for (const auto& o : s.objects) e->addObject(o);
  if (g_refine_within) {
    vantage::VisibilitySampling sampling;
    sampling.refine_within = *g_refine_within;
    e->setVisibilitySampling(sampling);
  }
  return e;
}

// Runs @p updates updates of @p trace twice over, from the same seed: first the engine alone,
// as deployed, keeping its facts at every @p naive_every-th update; then the same updates
// again with the naive baseline timed (and its facts compared) at those updates. The two
// passes are apart so that the baseline's million rays a run do not evict the engine's
// caches between its updates. Returns false when the baseline's facts differ.
bool runTrace(const BuiltScene& s, const std::string& scene_name, Trace trace, int updates, int naive_every,
              const vantage::EngineOptions& options, unsigned seed, TraceResult& out, double& first_full_ms) {
  out.scene = scene_name;
  out.trace = trace;
  std::map<int, std::set<std::string>> stated;  // by update
  {
    auto engine = makeEngine(s, options, withoutReachability());
    const auto t0 = Clock::now();
    engine->step(0.0);
    first_full_ms = msSince(t0);
    Mover mover(s, seed);
    for (int u = 1; u <= updates; ++u) {
      mover.apply(trace, *engine);
      const auto rays0 = vantage::Diagnostics(*engine).raysCast();
      const auto a = Clock::now();
      engine->step(0.1 * u);
      out.incremental.samples.push_back(msSince(a));
      out.rays.samples.push_back(static_cast<double>(vantage::Diagnostics(*engine).raysCast() - rays0));
      for (const auto& [name, n] : vantage::Diagnostics(*engine).lastStepEvaluations()) out.evaluations[name] += n;
      if (u % naive_every == 0) stated[u] = keys(vantage::Diagnostics(*engine).statedFacts());
    }
    out.kept_views = vantage::Diagnostics(*engine).keptViews();
  }
  auto engine = makeEngine(s, options, withoutReachability());
  engine->step(0.0);
  Mover mover(s, seed);
  for (int u = 1; u <= updates; ++u) {
    mover.apply(trace, *engine);
    engine->step(0.1 * u);
    if (u % naive_every != 0) continue;
    const auto b = Clock::now();
    const auto naive = vantage::Diagnostics(*engine).recomputeAll();
    out.naive.samples.push_back(msSince(b));
    const auto want = keys(naive);
    const auto& got = stated[u];
    if (want != got) {
      std::cerr << "vantage-bench: " << scene_name << ", " << traceName(trace) << ", update " << u
                << ": the engine's facts differ from the naive baseline's:\n";
      int shown = 0;
      for (const auto& f : want)
        if (!got.count(f) && shown++ < 10) std::cerr << "  missing " << f << "\n";
      for (const auto& f : got)
        if (!want.count(f) && shown++ < 20) std::cerr << "  extra   " << f << "\n";
      return false;
    }
    ++out.checked;
  }
  return true;
}

BeliefCost beliefCost(const BuiltScene& s, Trace trace, int updates, const vantage::EngineOptions& options,
                      unsigned seed) {
  BeliefCost out;
  out.trace = traceName(trace);
  for (const bool per_agent : {false, true}) {
    vantage::Deployment d = withoutReachability();
    d.beliefs = vantage::BeliefSetting{};
    d.beliefs->mode = per_agent ? vantage::BeliefSetting::Mode::PerAgent : vantage::BeliefSetting::Mode::Shared;
    auto engine = makeEngine(s, options, d);
    engine->step(0.0);
    Mover mover(s, seed);
    Stats& stats = per_agent ? out.per_agent : out.shared;
    for (int u = 1; u <= updates; ++u) {
      mover.apply(trace, *engine);
      const auto a = Clock::now();
      engine->step(0.1 * u);
      stats.samples.push_back(msSince(a));
    }
    const std::size_t facts = vantage::Diagnostics(*engine).statedFacts().size();
    (per_agent ? out.per_agent_facts : out.shared_facts) = facts;
    if (per_agent)
      for (const auto& m : engine->models()) out.divergences += engine->divergences(m).size();
  }
  return out;
}


// The engine's own full recomputation (every pair its culling keeps, every view traced anew),
// @p repeats times.
Stats fullRecomputation(const vantage::Engine& engine, int repeats) {
  Stats s;
  for (int k = 0; k < repeats; ++k) {
    const auto t0 = Clock::now();
    (void)vantage::Diagnostics(engine).recomputeAll(vantage::Diagnostics::Recompute::Culled);
    s.samples.push_back(msSince(t0));
  }
  return s;
}

// ---- visibility: throughput against the ceiling, and accuracy ------------------------------

RayEfficiency rayEfficiency(const BuiltScene& s, const vantage::EngineOptions& options, unsigned seed) {
  auto engine = makeEngine(s, options, perspectiveOnly());
  engine->step(0.0);
  RayEfficiency r;
  const auto rays0 = vantage::Diagnostics(*engine).raysCast();
  const auto t0 = Clock::now();
  (void)vantage::Diagnostics(*engine).recomputeAll(vantage::Diagnostics::Recompute::Culled);
  r.ms = msSince(t0);
  r.rays = vantage::Diagnostics(*engine).raysCast() - rays0;
  r.achieved_mrays = static_cast<double>(r.rays) / r.ms / 1000.0;
  r.own_scene = vantage::Diagnostics(*engine).measureRayThroughput(1 << 20, seed);
  r.ceiling = vantage::support::measureRayCeiling(vantage::Diagnostics(*engine).sceneGeometry(), engine->threads());
  return r;
}

// The sees relation alone on the scene, three ways: the engine's window, the paper's pixel
// grid, and a dense reference (a 160 x 160 window, every sample). Views are compared where
// the target lies wholly in the field, where both methods mean the same ratio.
std::vector<MethodAccuracy> visibilityAccuracy(const BuiltScene& s, const vantage::EngineOptions& options) {
  const auto d = without({"reachable", "isOn", "isIn", "isNextTo", "isLocatedAt", "looksAt", "pointsAt"});
  auto engine = makeEngine(s, options, d);
  engine->step(0.0);
  std::map<std::string, double> span_deg;  // angular size of each target from each viewer
  for (const auto& a : s.agents)
    for (const auto& o : s.objects) {
      const Vec3 eye = a.pose.translation() + Vec3{0, 0, 1.5};
      const double size = std::visit(
          [](const auto& shape) -> double {
            using T = std::decay_t<decltype(shape)>;
            if constexpr (std::is_same_v<T, vantage::sdk::BoxShape>) return shape.size.maxCoeff();
            else if constexpr (std::is_same_v<T, vantage::sdk::CylinderShape>) return std::max(2 * shape.radius, shape.height);
            else if constexpr (std::is_same_v<T, vantage::sdk::SphereShape>) return 2 * shape.radius;
            else return 0.0;
          },
          o.shape);
      span_deg[o.id + " by " + a.id] = 2 * std::atan2(0.5 * size, (o.pose.translation() - eye).norm()) * 180 / M_PI;
    }
  vantage::VisibilitySampling dense;
  dense.samples_per_axis = 160;
  engine->setVisibilitySampling(dense);
  const auto reference = visibleViews(vantage::Diagnostics(*engine).recomputeAll(vantage::Diagnostics::Recompute::Naive));
  std::vector<MethodAccuracy> out;
  for (const auto method : {vantage::VisibilitySampling::Method::Window, vantage::VisibilitySampling::Method::PixelGrid}) {
    vantage::VisibilitySampling sampling;
    sampling.method = method;
    if (g_refine_within) sampling.refine_within = *g_refine_within;
    engine->setVisibilitySampling(sampling);
    MethodAccuracy m;
    m.method = method == vantage::VisibilitySampling::Method::Window
                   ? "engine (window, 20x20 then 40x40)"
                   : "paper (fixed " + std::to_string(sampling.grid_width) + "x" + std::to_string(sampling.grid_height) + " grid)";
    const auto t0 = Clock::now();
    const auto views = visibleViews(vantage::Diagnostics(*engine).recomputeAll(vantage::Diagnostics::Recompute::Culled));
    m.ms = msSince(t0);
    int agree = 0;
    double sum = 0, small_sum = 0;
    for (const auto& [key, ref] : reference) {
      if (ref.in_field < 0.999 || !views.count(key)) continue;
      const VisibleView& v = views.at(key);
      const double error = std::abs(v.ratio - ref.ratio);
      ++m.views;
      sum += error;
      m.worst_error = std::max(m.worst_error, error);
      agree += v.visible == ref.visible;
      if (span_deg.count(key) && span_deg[key] < 2.0) {
        ++m.small_views;
        small_sum += error;
      }
    }
    if (m.views > 0) {
      m.mean_error = sum / m.views;
      m.agreement = static_cast<double>(agree) / m.views;
    }
    if (m.small_views > 0) m.small_mean_error = small_sum / m.small_views;
    out.push_back(m);
  }
  return out;
}

// ---- the grid of sizes ----------------------------------------------------------------------

double fittedExponent(const std::vector<std::pair<double, double>>& points) {
  if (points.size() < 2) return 0.0;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& [n, t] : points) {
    const double x = std::log(n), y = std::log(std::max(t, 1e-9));
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double m = static_cast<double>(points.size());
  return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

GridCell gridCell(int objects, int agents, const vantage::EngineOptions& options, unsigned seed, int updates,
                  bool with_naive) {
  GridCell c;
  c.objects = objects;
  c.agents = agents;
  const BuiltScene s = buildScene({"grid", agents, objects, objects >= 1000}, seed);
  const double heap0 = heapMiB();
  auto engine = makeEngine(s, options, withoutReachability());
  engine->step(0.0);
  c.heap_mib = heapMiB() - heap0;
  c.facts = vantage::Diagnostics(*engine).statedFacts().size();
  c.full_ms = fullRecomputation(*engine, objects * agents >= 3000 ? 1 : 3).pct(0.5);
  Mover mover(s, seed);
  Stats inc;
  for (int u = 1; u <= updates; ++u) {
    mover.apply(Trace::OneObject, *engine);
    const auto t0 = Clock::now();
    engine->step(0.1 * u);
    inc.samples.push_back(msSince(t0));
  }
  c.incremental_ms = inc.pct(0.5);
  // Then an agent walks (its eyes move: every view of it is traced anew), as many updates.
  Stats walk;
  for (int u = 1; u <= updates; ++u) {
    mover.apply(Trace::Walk, *engine);
    const auto t0 = Clock::now();
    engine->step(0.1 * (updates + u));
    walk.samples.push_back(msSince(t0));
  }
  c.walk_ms = walk.pct(0.5);
  if (with_naive) {
    const auto t0 = Clock::now();
    (void)vantage::Diagnostics(*engine).recomputeAll(vantage::Diagnostics::Recompute::Naive);
    c.naive_ms = msSince(t0);
  }
  return c;
}

ReachResult reachBench(const std::string& urdf, const vantage::EngineOptions& options, unsigned seed, int targets) {
  vantage::Engine e(vantage::Deployment{}, options);
  vantage::AgentSpec panda;
  panda.id = "PANDA";
  panda.kind = vantage::EntityKind::Robot;
  panda.urdf = urdf;
  panda.pose = poseAt({0, 0, 0.75});
  panda.end_effectors = {"panda_link8"};
  e.addAgent(panda);
  e.addObject({"TABLE", vantage::sdk::BoxShape{{1.2, 1.2, 0.05}}, poseAt({0.4, 0, 0.725}), false});
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(0.25, 0.7), y(-0.45, 0.45), z(0.8, 1.3);
  // One target, moved to each place in turn: the scene stays the same size.
  e.addObject({"TARGET", vantage::sdk::BoxShape{{0.04, 0.04, 0.04}}, poseAt({0.4, 0, 1.0}), true});
  e.addObject({"FAR", vantage::sdk::BoxShape{{0.04, 0.04, 0.04}}, poseAt({5, 0, 1}), true});
  e.step(0.0);
  ReachResult r;
  double total_ms = 0;
  const std::uint64_t solves0 = vantage::Diagnostics(e).ikSolves();
  const double solver0 = vantage::Diagnostics(e).ikSeconds();
  for (int i = 0; i < targets; ++i) {
    e.move("TARGET", poseAt({x(rng), y(rng), z(rng)}));
    e.step(1.0 + i);
    const auto t0 = Clock::now();
    for (const auto& f : e.query("reachable", "PANDA", "TARGET", 1.0 + i)) (void)f;
    total_ms += msSince(t0);
    for (const auto& f : e.facts("PANDA"))
      if (f.subject == "TARGET" && f.predicate == "isReachable" && f.object == "true") ++r.reached;
    ++r.queries;
  }
  r.per_query_us = total_ms * 1000.0 / targets;
  r.solves = vantage::Diagnostics(e).ikSolves() - solves0;
  r.solves_per_s = static_cast<double>(r.solves) / std::max(1e-9, vantage::Diagnostics(e).ikSeconds() - solver0);
  const int far_queries = 200;
  const auto t0 = Clock::now();
  for (int i = 0; i < far_queries; ++i) e.query("reachable", "PANDA", "FAR", 1.0 + targets + i);
  r.obvious_false_us = msSince(t0) * 1000.0 / far_queries;
  return r;
}

}  // namespace vantage::bench

#pragma once
// The engine's own benches (vantage-bench's main.cpp runs them): motion traces against the
// naive baseline, what per-agent beliefs cost, the full recomputation, visibility against
// the ray ceiling and the paper's method, the grid of sizes, reachability on the Panda; and
// the measurement helpers they share.

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "scenes.hpp"
#include "support/ray_ceiling.hpp"
#include "vantage/diagnostics.hpp"
#include "vantage/engine.hpp"

namespace vantage::bench {

using Clock = std::chrono::steady_clock;
using vantage::Vec3;

inline double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

inline std::string fmt(double v, int precision = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(precision) << v;
  return o.str();
}

struct Stats {
  std::vector<double> samples;
  // Nearest rank: the smallest sample with at least q of the samples at or below it.
  double pct(double q) const {
    if (samples.empty()) return 0;
    std::vector<double> s = samples;
    std::sort(s.begin(), s.end());
    const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(s.size())));
    return s[std::clamp<std::size_t>(rank, 1, s.size()) - 1];
  }
  double max() const { return samples.empty() ? 0 : *std::max_element(samples.begin(), samples.end()); }
  std::string triple() const { return fmt(pct(0.5), 3) + " / " + fmt(pct(0.99), 3) + " / " + fmt(max(), 3); }
};

// Bytes the allocator has handed out (heap and mmap'd blocks): what an engine holds.
inline double heapMiB() {
  const struct mallinfo2 m = mallinfo2();
  return static_cast<double>(m.uordblks + m.hblkhd) / (1024.0 * 1024.0);
}

inline std::set<std::string> keys(const std::vector<vantage::sdk::Fact>& facts) {
  std::set<std::string> out;
  for (const auto& f : facts) out.insert("[" + f.model + "] " + f.subject + " " + f.predicate + " " + f.object);
  return out;
}

struct TraceResult {
  std::string scene;
  Trace trace;
  Stats incremental, naive;
  Stats rays;  // cast by each incremental update
  std::size_t checked = 0;
  std::map<std::string, std::uint64_t> evaluations;  // pairs evaluated over the trace, per relation
  vantage::KeptViewStats kept_views;                  // at the end of the engine's pass
};

// The kept views' bound of every engine the bench builds (--kept-views-mib; unset: the default).
extern std::optional<double> g_kept_views_mib;
// The visibility refinement margin of every engine the bench builds (--refine-within; unset: the default).
extern std::optional<double> g_refine_within;

inline long peakRssKiB() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

// What per-agent beliefs cost: the same trace on two engines in this run, one computing every
// model on the scene (beliefs: shared), one keeping each agent's belief (per_agent).
struct BeliefCost {
  std::string trace;
  Stats shared, per_agent;
  std::size_t shared_facts = 0, per_agent_facts = 0, divergences = 0;
};
struct RayEfficiency {
  double achieved_mrays = 0;  // by the visibility queries of a full recomputation
  std::uint64_t rays = 0;
  double ms = 0;
  vantage::RayThroughput own_scene;  // the engine's own ray scene, random points: the layout's cost
  vantage::support::RayCeiling ceiling;  // raw Embree on the same triangles: the target's measure
};

struct MethodAccuracy {
  std::string method;
  double ms = 0;            // the sees relation over every (object, agent) pair
  double mean_error = 0;    // |ratio - reference| over views wholly in the field
  double worst_error = 0;
  double agreement = 0;     // share of those views where isVisible is the reference's
  double small_mean_error = 0;  // over the views where the target spans under 2 degrees
  int views = 0, small_views = 0;
};

struct GridCell {
  int objects = 0, agents = 0;
  double full_ms = 0, incremental_ms = 0, walk_ms = 0, naive_ms = -1, heap_mib = 0;
  std::size_t facts = 0;
};

// Reachability on the Panda: targets spread over its workspace, and an obvious false- (far
// out of reach), each timed as one engine query.
struct ReachResult {
  int queries = 0, reached = 0;
  double per_query_us = 0, obvious_false_us = 0;
  double solves_per_s = 0;  // IK solves over the time spent in the solver
  std::uint64_t solves = 0;
};

// The exponent k of the least-squares fit t ~ n^k over @p points (n, t); 0 with fewer than two.
double fittedExponent(const std::vector<std::pair<double, double>>& points);

// A deployment with the named relations switched off.
vantage::Deployment without(const std::vector<std::string>& relations);
vantage::Deployment withoutReachability();
// Only the perspective relations (sees, looksAt, pointsAt): where the rays are.
vantage::Deployment perspectiveOnly();
std::unique_ptr<vantage::Engine> makeEngine(const BuiltScene& s, const vantage::EngineOptions& options,
                                            const vantage::Deployment& d);
// Runs @p updates updates of @p trace twice over, from the same seed: the engine alone, then
// the naive baseline at every @p naive_every-th update; false when their facts differ.
bool runTrace(const BuiltScene& s, const std::string& scene_name, Trace trace, int updates, int naive_every,
              const vantage::EngineOptions& options, unsigned seed, TraceResult& out, double& first_full_ms);
BeliefCost beliefCost(const BuiltScene& s, Trace trace, int updates, const vantage::EngineOptions& options, unsigned seed);
// The engine's own full recomputation (every pair its culling keeps, every view traced anew),
// @p repeats times.
Stats fullRecomputation(const vantage::Engine& engine, int repeats);
RayEfficiency rayEfficiency(const BuiltScene& s, const vantage::EngineOptions& options, unsigned seed);
// The sees relation alone on the scene, three ways: the engine's window, the paper's pixel
// grid, and a dense reference.
std::vector<MethodAccuracy> visibilityAccuracy(const BuiltScene& s, const vantage::EngineOptions& options);
GridCell gridCell(int objects, int agents, const vantage::EngineOptions& options, unsigned seed, int updates,
                  bool with_naive);
ReachResult reachBench(const std::string& urdf, const vantage::EngineOptions& options, unsigned seed, int targets);

}  // namespace vantage::bench

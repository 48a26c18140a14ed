// vantage-bench: the real engine on procedural, seeded scenes and motion traces, side by side
// with a naive baseline (every pair recomputed at every update, one ray at a time, nothing
// culled) whose facts must equal the engine's before any timing counts; with the paper's
// fixed-pixel-grid visibility and a dense reference for accuracy; and with the raw Embree
// throughput of the same ray-casting scene as the ceiling.
#include <CLI/CLI.hpp>
#include <malloc.h>

#include <algorithm>
#include <thread>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "budget_bench.hpp"
#include "engine_bench.hpp"
#include "plot.hpp"
#include "mesh_bench.hpp"
#include "reach_bench.hpp"
#include "scenes.hpp"
#include "serve_bench.hpp"
#include "scale_bench.hpp"
#include "soak_bench.hpp"
#include "vantage/engine.hpp"
#include <vantage/diagnostics.hpp>
#include "vantage/error.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

using namespace vantage::bench;
using vantage::sdk::testing::poseAt;

int main(int argc, char** argv) {
  CLI::App app{"vantage-bench: the engine against a naive baseline, the paper's visibility method and the ray ceiling"};
  bool smoke = false, no_grid = false, no_accuracy = false;
  unsigned seed = 7;
  int updates = 300, large_updates = 30, baseline_every = 0;
  unsigned threads = 0;
  std::string report, plot, only, only_trace, urdf;
  std::vector<std::string> plugin_paths;
  app.add_option("--panda", urdf, "the Panda URDF, for the reachability figures (examples/robots/panda/panda_arm.urdf)");
  app.add_flag("--smoke", smoke, "the smallest scene, 20 updates per trace, no grid: outputs compared, nothing judged");
  app.add_option("--seed", seed, "seed of the scenes and traces");
  app.add_option("--updates", updates, "updates per trace on the table and medium scenes");
  app.add_option("--large-updates", large_updates, "updates per trace on the large scene");
  app.add_option("--scene", only, "only this scene: table, medium or large (and no grid)");
  app.add_option("--trace", only_trace, "only this trace: one, several, gaze or walk");
  app.add_option("--baseline-every", baseline_every,
                 "time the naive baseline (and compare facts) every Nth update (default: every update; every 10th on the large scene)");
  app.add_flag("--no-grid", no_grid, "skip the grid of sizes (objects 10 to 1000, agents 1 to 10)");
  bool grid_only = false;
  app.add_flag("--grid-only", grid_only, "measure the grid of sizes only (and its fitted exponents)");
  app.add_flag("--no-accuracy", no_accuracy, "skip the visibility accuracy comparison");
  app.add_option("--report", report, "write the results as Markdown to this file");
  app.add_option("--plot", plot, "write the scaling curves of the grid as SVG to this file");
  app.add_option("--plugin-path", plugin_paths, "extra plugin directory");
  app.add_option("--kept-views-mib", g_kept_views_mib,
                 "the memory bound of visibility's kept views, MiB (0: none; default: the deployment default)");
  app.add_option("--refine-within", g_refine_within,
                 "visibility's refinement margin (VisibilitySampling::refine_within; default: the engine's, 1)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--threads", threads, "the engine's threads (0: one per core; the naive baseline always runs on one)");
  bool serve_only = false, reach_only = false;
  app.add_flag("--reach", reach_only, "measure the reachability search only (needs --panda)");
  int serve_updates = 300;
  app.add_flag("--serve", serve_only, "measure the live host only (vantage serve over loopback, medium scene)");
  app.add_option("--serve-updates", serve_updates, "updates of the 30 Hz run of --serve");
  int budget_updates = 0;
  double budget_seconds = vantage::Deployment::kDefaultFrameBudget;
  app.add_option("--budget-trace", budget_updates,
                 "measure the frame budget only: this many perceptions at 30 Hz of an agent walking, on the medium and large "
                 "scenes (--scene: one), every update whole against within the budget (150 for the report)");
  app.add_option("--frame-budget", budget_seconds, "the budget of --budget-trace, seconds")->capture_default_str();
  int soak_updates = 0;
  app.add_option("--soak", soak_updates, "measure memory only: this many updates of the table scene (100000 for the report)");
  std::vector<int> scale_sizes;
  app.add_option("--scale", scale_sizes,
                 "measure scene size only: load and first step for these object counts (the report: 2500 5000 10000 20000)");
  int mesh_files = 0;
  std::string mesh_dir;
  app.add_option("--meshes", mesh_files, "measure mesh import only: this many distinct files of each format (100 for the report)");
  app.add_option("--mesh-dir", mesh_dir, "the seed meshes of --meshes: cube.stl, cube.obj, cube.dae, cube.gltf (tests/data/meshes)");
  CLI11_PARSE(app, argc, argv);

  vantage::EngineOptions options;
  options.plugin_paths = plugin_paths;
  options.threads = threads;
  const unsigned engine_threads = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  std::cout << "vantage-bench: the engine on " << engine_threads << " thread" << (engine_threads == 1 ? "" : "s")
            << " (" << std::thread::hardware_concurrency() << " cores here); the naive baseline on one\n";
  if (serve_only) {
    std::ostringstream serve_md;
    const bool ok = vantage::bench::runServeBench(buildScene({"medium", 3, 100, false}, seed), options, seed,
                                                  serve_updates, serve_md);
    if (!report.empty()) {
      std::ofstream out(report);
      out << "## The live host (`vantage-bench --serve`)\n\n" << serve_md.str();
    }
    return ok ? 0 : 3;
  }
  if (budget_updates > 0) {
    std::ostringstream budget_md;
    bool ok = true;
    bool header = true;
    for (const SceneSpec& spec : {SceneSpec{"medium", 3, 100, false}, SceneSpec{"large", 10, 1000, true}}) {
      if (!only.empty() && only != spec.name) continue;
      ok = vantage::bench::runBudgetBench(buildScene(spec, seed), spec.name, options, seed, budget_updates,
                                          budget_seconds, budget_md, header) && ok;
      header = false;
    }
    if (!report.empty()) {
      std::ofstream out(report);
      out << "## The frame budget (`vantage-bench --budget-trace " << budget_updates << "`)\n\n" << budget_md.str();
    }
    return ok ? 0 : 3;
  }
  if (!scale_sizes.empty()) {
    std::ostringstream scale_md;
    const bool ok = vantage::bench::runScaleBench(scale_sizes, options, scale_md);
    if (!report.empty()) {
      std::ofstream out(report);
      out << "## Scene size (`vantage-bench --scale`)\n\n" << scale_md.str();
    }
    return ok ? 0 : 3;
  }
  if (mesh_files > 0) {
    if (mesh_dir.empty()) {
      std::cerr << "vantage-bench: --meshes needs --mesh-dir DIR\n";
      return 2;
    }
    std::ostringstream mesh_md;
    const bool ok = vantage::bench::runMeshBench(mesh_dir, mesh_files, mesh_md);
    if (!report.empty()) {
      std::ofstream out(report);
      out << "## Mesh import (`vantage-bench --meshes " << mesh_files << "`)\n\n" << mesh_md.str();
    }
    return ok ? 0 : 3;
  }
  if (soak_updates > 0) {
    std::ostringstream soak_md;
    const bool flat = vantage::bench::runSoakBench(buildScene({"table", 2, 6, false}, seed), options, seed,
                                                   soak_updates, soak_md);
    if (!report.empty()) {
      std::ofstream out(report);
      out << "## Memory over a long run (`vantage-bench --soak " << soak_updates << "`)\n\n" << soak_md.str();
    }
    return flat ? 0 : 3;
  }
  if (reach_only) {
    if (urdf.empty()) {
      std::cerr << "vantage-bench: --reach needs --panda URDF\n";
      return 2;
    }
    std::ostringstream reach_md;
    const auto r = vantage::bench::runReachSearchBench(urdf, seed, smoke ? 4 : 40, reach_md);
    if (!report.empty()) {
      std::ofstream out(report);
      out << "## The reachability search (`vantage-bench --reach`)\n" << reach_md.str();
    }
    return r.sealed_true == 0 ? 0 : 3;
  }
  std::vector<SceneSpec> scenes{{"table", 2, 6, false}, {"medium", 3, 100, false}, {"large", 10, 1000, true}};
  if (smoke) {
    scenes.resize(1);
    updates = 20;
    no_grid = true;
  }
  if (!only.empty()) {
    scenes.erase(std::remove_if(scenes.begin(), scenes.end(), [&](const SceneSpec& s) { return s.name != only; }),
                 scenes.end());
    if (scenes.empty()) {
      std::cerr << "vantage-bench: --scene " << only << ": no such scene (table, medium, large)\n";
      return 2;
    }
    no_grid = true;
  }
  if (grid_only) {
    scenes.clear();
    no_grid = false;
  }
  if (!only_trace.empty() && only_trace != "one" && only_trace != "several" && only_trace != "gaze" && only_trace != "walk") {
    std::cerr << "vantage-bench: --trace " << only_trace << ": no such trace (one, several, gaze, walk)\n";
    return 2;
  }

  std::ostringstream md, full_md, rays_md, accuracy_md, beliefs_md;
  beliefs_md << "| scene | trace | updates | shared p50 / p99 / max (ms) | per_agent p50 / p99 / max (ms) | per_agent / shared (p50) | facts shared / per_agent | divergences at the end |\n"
             << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  md << "| scene | agents / objects | trace | updates | engine p50 / p99 / max (ms) | naive p50 / p99 / max (ms) | p99 speed-up | checked |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  full_md << "| scene | engine full recomputation p50 / p99 / max (ms) | naive full (ms, p50) | one object moves, engine p50 (% of full) | facts | engine heap (MiB) |\n"
          << "| --- | --- | --- | --- | --- | --- |\n";
  rays_md << "| scene | triangles | visibility rays | rays/s achieved | ceiling: raw Embree, flat BVH, occluded packets of 16 | achieved / ceiling | the engine's own ray scene, packets of 16 |\n"
          << "| --- | --- | --- | --- | --- | --- | --- |\n";
  accuracy_md << "| scene | method | sees over all pairs (ms) | views compared | mean / worst error | same decision | mean error, targets under 2 deg (views) |\n"
              << "| --- | --- | --- | --- | --- | --- | --- |\n";
  bool all_equal = true;
  std::map<std::string, TraceResult> one_object;  // per scene: the one-object-moves trace
  std::map<std::string, Stats> full;               // per scene: the engine's full recomputation
  std::map<std::string, RayEfficiency> efficiency;
  std::optional<ReachResult> reach;
  std::optional<vantage::bench::ReachSearchFigures> search;
  std::ostringstream search_md;
  std::vector<GridCell> grid;
  try {
    for (const auto& spec : scenes) {
      const BuiltScene s = buildScene(spec, seed);
      const bool large = spec.objects >= 1000;
      const int n = large ? large_updates : updates;
      for (Trace trace : {Trace::OneObject, Trace::SeveralObjects, Trace::Gaze, Trace::Walk}) {
        if (!only_trace.empty() && only_trace != traceKey(trace)) continue;
        TraceResult r;
        double first_ms = 0;
        const int naive_every = baseline_every > 0 ? baseline_every : large ? 10 : 1;
        if (!runTrace(s, spec.name, trace, n, naive_every, options, seed, r, first_ms)) {
          all_equal = false;
          break;
        }
        const double speedup = r.naive.pct(0.99) / std::max(1e-6, r.incremental.pct(0.99));
        std::cout << spec.name << " (" << spec.agents << " agents, " << spec.objects << " objects), "
                  << traceName(trace) << ", " << n << " updates: engine p50 / p99 / max " << r.incremental.triple()
                  << " ms; naive " << r.naive.triple() << " ms; facts equal on " << r.checked << " updates\n";
        std::cout << "  rays per update p50 / p99 / max " << fmt(r.rays.pct(0.5), 0) << " / " << fmt(r.rays.pct(0.99), 0)
                  << " / " << fmt(r.rays.max(), 0) << "; pairs evaluated per update:";
        for (const auto& [name, count] : r.evaluations)
          std::cout << " " << name << " " << fmt(double(count) / std::max<std::size_t>(1, r.incremental.samples.size()), 1);
        std::cout << "\n  kept views: " << fmt(double(r.kept_views.bytes) / (1 << 20), 1) << " MiB in "
                  << r.kept_views.views << " views (bound " << fmt(double(r.kept_views.limit) / (1 << 20), 0)
                  << " MiB), " << r.kept_views.evictions << " evicted, " << r.kept_views.misses
                  << " traced anew after eviction, of " << r.kept_views.leases << " queries\n";
        if (trace == Trace::OneObject) one_object[spec.name] = r;
        md << "| " << spec.name << " | " << spec.agents << " / " << spec.objects << " | " << traceName(trace) << " | " << n
           << " | " << r.incremental.triple() << " | " << r.naive.triple() << " | " << fmt(speedup, 1) << "x | "
           << r.checked << " |\n";
      }
      if (!all_equal) break;

      // Per-agent beliefs against one shared scene, same traces, same run.
      if (spec.name == "medium" || (smoke && spec.name == "table")) {
        for (Trace trace : {Trace::OneObject, Trace::Gaze, Trace::Walk}) {
          if (!only_trace.empty() && only_trace != traceKey(trace)) continue;
          const BeliefCost c = beliefCost(s, trace, n, options, seed);
          const double ratio = c.per_agent.pct(0.5) / std::max(1e-9, c.shared.pct(0.5));
          std::cout << spec.name << ", " << c.trace << ": beliefs shared p50 / p99 / max " << c.shared.triple()
                    << " ms, per_agent " << c.per_agent.triple() << " ms (" << fmt(ratio, 2) << "x at p50); facts "
                    << c.shared_facts << " / " << c.per_agent_facts << ", " << c.divergences << " divergences\n";
          beliefs_md << "| " << spec.name << " | " << c.trace << " | " << n << " | " << c.shared.triple() << " | "
                     << c.per_agent.triple() << " | " << fmt(ratio, 2) << "x | " << c.shared_facts << " / "
                     << c.per_agent_facts << " | " << c.divergences << " |\n";
        }
      }

      // The engine's full recomputation, and what one engine holds.
      const double heap0 = heapMiB();
      auto engine = makeEngine(s, options, withoutReachability());
      engine->step(0.0);
      const double heap = heapMiB() - heap0;
      const Stats f = fullRecomputation(*engine, large ? 3 : spec.objects >= 100 ? 10 : 30);
      full[spec.name] = f;
      const std::size_t facts = vantage::Diagnostics(*engine).statedFacts().size();
      engine.reset();
      const auto one = one_object.find(spec.name);
      const double naive50 = one != one_object.end() ? one->second.naive.pct(0.5) : 0;
      const double inc50 = one != one_object.end() ? one->second.incremental.pct(0.5) : 0;
      std::cout << spec.name << ": engine full recomputation p50 / p99 / max " << f.triple() << " ms (" << f.samples.size()
                << " runs), " << facts << " facts; engine heap " << fmt(heap, 1) << " MiB\n";
      full_md << "| " << spec.name << " | " << f.triple() << " | " << (naive50 > 0 ? fmt(naive50, 1) : "-") << " | "
              << (inc50 > 0 ? fmt(inc50, 3) + " (" + fmt(100 * inc50 / f.pct(0.5), 1) + "%)" : "-") << " | " << facts
              << " | " << fmt(heap, 1) << " |\n";

      const RayEfficiency e = rayEfficiency(s, options, seed);
      efficiency[spec.name] = e;
      std::cout << spec.name << ": visibility queries " << e.rays << " rays in " << fmt(e.ms, 1) << " ms = "
                << fmt(e.achieved_mrays) << " Mrays/s; ceiling on the same " << e.ceiling.triangles
                << " triangles (raw Embree, one flat BVH, occluded packets of 16, the engine's window pattern over "
                << e.ceiling.views << " views, " << fmt(100 * e.ceiling.met, 0) << "% of its rays meeting a surface) "
                << fmt(e.ceiling.mrays_per_s) << " Mrays/s; the engine's own ray scene "
                << fmt(e.own_scene.packet_mrays_per_s) << " in packets of 16\n";
      rays_md << "| " << spec.name << " | " << e.ceiling.triangles << " | " << e.rays << " | " << fmt(e.achieved_mrays) << " M | "
              << fmt(e.ceiling.mrays_per_s) << " M | " << fmt(100 * e.achieved_mrays / std::max(1e-9, e.ceiling.mrays_per_s), 0)
              << "% | " << fmt(e.own_scene.packet_mrays_per_s) << " M |\n";

      if (!no_accuracy && !large) {
        for (const auto& m : visibilityAccuracy(s, options)) {
          std::cout << spec.name << ": visibility, " << m.method << ": " << fmt(m.ms, 1) << " ms; over " << m.views
                    << " views wholly in the field, error mean " << fmt(m.mean_error, 4) << " worst "
                    << fmt(m.worst_error, 4) << ", same decision " << fmt(100 * m.agreement, 1) << "%; targets under 2 deg: mean error "
                    << fmt(m.small_mean_error, 4) << " (" << m.small_views << " views)\n";
          accuracy_md << "| " << spec.name << " | " << m.method << " | " << fmt(m.ms, 1) << " | " << m.views << " | "
                      << fmt(m.mean_error, 4) << " / " << fmt(m.worst_error, 4) << " | " << fmt(100 * m.agreement, 1)
                      << "% | " << fmt(m.small_mean_error, 4) << " (" << m.small_views << ") |\n";
        }
      }
    }
    if (all_equal && !no_grid) {
      for (int agents : {1, 3, 10})
        for (int objects : {10, 30, 100, 300, 1000}) {
          const GridCell c = gridCell(objects, agents, options, seed, 20, objects * agents <= 1000);
          grid.push_back(c);
          std::cout << "grid " << objects << " objects x " << agents << " agents: full " << fmt(c.full_ms, 2)
                    << " ms, one object moves " << fmt(c.incremental_ms, 3) << " ms, an agent walks "
                    << fmt(c.walk_ms, 3) << " ms (p50 of 20 each), naive "
                    << (c.naive_ms >= 0 ? fmt(c.naive_ms, 1) + " ms" : "not run") << ", " << c.facts << " facts, heap "
                    << fmt(c.heap_mib, 1) << " MiB\n";
        }
    }
  } catch (const vantage::InputError& e) {
    std::cerr << "vantage-bench: error: " << e.what() << "\n";
    return 2;
  }
  if (!all_equal) return 3;
  if (!urdf.empty()) {
    try {
      const ReachResult r = reachBench(urdf, options, seed, smoke ? 10 : 200);
      reach = r;
      search = vantage::bench::runReachSearchBench(urdf, seed, smoke ? 2 : 40, search_md);
      std::cout << "reachability (Panda): " << r.reached << " of " << r.queries << " workspace targets reached; "
                << fmt(r.per_query_us, 1) << " us per engine query; " << r.solves << " IK solves = "
                << fmt(r.solves_per_s, 0) << " solves/s on one core; an obvious false-: " << fmt(r.obvious_false_us, 2)
                << " us per engine query\n";
    } catch (const vantage::InputError& e) {
      std::cerr << "vantage-bench: error: " << e.what() << "\n";
      return 2;
    }
  }

  // The targets, each with its status; a scene or measure not run says so.
  std::ostringstream targets;
  auto target = [&](const std::string& what, bool ran, bool met, const std::string& how) {
    targets << "- " << what << ": " << (!ran ? "not run" : met ? "met" : "missed") << (how.empty() ? "" : " (" + how + ")")
            << "\n";
  };
  {
    const auto m = one_object.find("medium");
    const bool ran = m != one_object.end() && !m->second.naive.samples.empty();
    const double p99 = ran ? m->second.incremental.pct(0.99) : 0, naive = ran ? m->second.naive.pct(0.99) : 0;
    target("3 agents / 100 objects, one object moving: p99 at least 10x faster than the naive baseline", ran,
           ran && naive >= 10 * p99, ran ? fmt(naive / p99, 1) + "x" : "");
    target("3 agents / 100 objects, one object moving: p99 under 10 ms", ran, ran && p99 < 10,
           ran ? fmt(p99, 2) + " ms" + (p99 < 10 ? "" : ", " + fmt(p99 / 10, 2) + "x over") : "");
    const auto fm = full.find("medium");
    const bool both = ran && fm != full.end();
    const double p50 = both ? m->second.incremental.pct(0.5) : 0, full50 = both ? fm->second.pct(0.5) : 0;
    target("one object moving costs at most 10% of a full recomputation (medium, p50)", both,
           both && p50 <= 0.1 * full50, both ? fmt(100 * p50 / full50, 1) + "% of the engine's own full recomputation" : "");
    const auto l = full.find("large");
    const bool large = l != full.end();
    const double full99 = large ? l->second.pct(0.99) : 0;
    target("10 agents / 1000 objects: full recomputation p99 under 100 ms", large, large && full99 < 100,
           large ? fmt(full99, 1) + " ms" + (full99 < 100 ? "" : ", " + fmt(full99 / 100, 1) + "x over") : "");
    const auto e = efficiency.find(scenes.back().name);
    const bool rays = e != efficiency.end() && e->second.ceiling.mrays_per_s > 0;
    const double share = rays ? e->second.achieved_mrays / e->second.ceiling.mrays_per_s : 0;
    target("visibility rays reach 50% of the ray ceiling (" + (rays ? e->first : std::string("-")) +
               " scene: raw Embree, one flat BVH of its triangles, occluded packets of 16)",
           rays, share >= 0.5, rays ? fmt(100 * share, 0) + "%" + (share >= 0.5 ? "" : ", " + fmt(0.5 / std::max(share, 1e-9), 1) + "x short") : "");
    target("20,000 reachability IK solves a second on one core (Panda)", reach.has_value(),
           reach && reach->solves_per_s >= 20000,
           reach ? fmt(reach->solves_per_s, 0) + " solves/s" +
                       (reach->solves_per_s >= 20000 ? "" : ", " + fmt(20000 / reach->solves_per_s, 1) + "x short")
                 : "");
    target("an obvious false- in under 5 us", reach.has_value(), reach && reach->obvious_false_us < 5,
           reach ? fmt(reach->obvious_false_us, 2) + " us through the engine" : "");
    target("reachability search: recall of true at least 98% on scenes with known answers", search.has_value(),
           search && search->recall >= 0.98, search ? fmt(100 * search->recall, 1) + "%" : "");
    target("reachability search: no sealed target answered true", search.has_value(), search && search->sealed_true == 0,
           search ? std::to_string(search->sealed_true) + " answered true" : "");
    target("reachability search: Panda query under 2 ms at the median", search.has_value(),
           search && search->panda_median_ms < 2, search ? fmt(search->panda_median_ms, 3) + " ms" : "");
    target("reachability search: false- under 5 us", search.has_value(), search && search->false_minus_us < 5,
           search ? fmt(search->false_minus_us, 2) + " us" : "");
  }
  std::cout << "targets:\n" << targets.str() << "peak memory " << peakRssKiB() / 1024 << " MiB\n";

  md << "\nFull recomputation (the engine's own path, every view traced anew) and memory:\n\n" << full_md.str();
  md << "\nVisibility ray throughput against the ceiling (raw Embree on the same triangles):\n\n" << rays_md.str();
  md << "\nPer-agent beliefs against one shared scene (the same trace on two engines, this run):\n\n" << beliefs_md.str();
  if (!no_accuracy) md << "\nVisibility accuracy against a dense reference (160 x 160 rays a view):\n\n" << accuracy_md.str();
  if (reach)
    md << "\nReachability on the Panda: " << reach->reached << " of " << reach->queries << " workspace targets reached, "
       << fmt(reach->per_query_us, 1) << " us per engine query, " << fmt(reach->solves_per_s, 0)
       << " IK solves/s; an obvious `false-` " << fmt(reach->obvious_false_us, 2) << " us per engine query.\n";
  md << search_md.str();
  if (grid_only) md.str("");
  if (!grid.empty()) {
    md << "\nGrid of sizes (one object moving, then an agent walking: p50 of 20 updates each; naive run where objects x agents <= 1000):\n\n"
       << "| objects | agents | facts | engine full (ms) | one object moves (ms) | an agent walks (ms) | naive full (ms) | engine heap (MiB) |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& c : grid)
      md << "| " << c.objects << " | " << c.agents << " | " << c.facts << " | " << fmt(c.full_ms, 2) << " | "
         << fmt(c.incremental_ms, 3) << " | " << fmt(c.walk_ms, 3) << " | " << (c.naive_ms >= 0 ? fmt(c.naive_ms, 1) : "-")
         << " | " << fmt(c.heap_mib, 1) << " |\n";
    // How each cost grows: t ~ n^k fitted by least squares over the objects at each agent
    // count, and over the agents at each object count.
    md << "\nFitted growth (t ~ n^k, least squares on the grid's p50s):\n\n"
       << "| over | at | full recomputation | one object moves | an agent walks |\n| --- | --- | --- | --- | --- |\n";
    std::cout << "fitted growth t ~ n^k (full / one object / walk):\n";
    auto fit = [&](bool over_objects, int at) {
      std::vector<std::pair<double, double>> full_pts, one_pts, walk_pts;
      for (const auto& c : grid) {
        if ((over_objects ? c.agents : c.objects) != at) continue;
        const double n = over_objects ? c.objects : c.agents;
        full_pts.emplace_back(n, c.full_ms);
        one_pts.emplace_back(n, c.incremental_ms);
        walk_pts.emplace_back(n, c.walk_ms);
      }
      const std::string over = over_objects ? "objects" : "agents";
      const std::string where = std::to_string(at) + (over_objects ? " agents" : " objects");
      const std::string ks = fmt(fittedExponent(full_pts), 2) + " | " + fmt(fittedExponent(one_pts), 2) + " | " +
                             fmt(fittedExponent(walk_pts), 2);
      md << "| " << over << " | " << where << " | " << ks << " |\n";
      std::cout << "  over " << over << " at " << where << ": " << ks << "\n";
    };
    for (int agents : {1, 3, 10}) fit(true, agents);
    for (int objects : {10, 100, 1000}) fit(false, objects);
  }
  if (!grid_only) md << "\nTargets:\n\n" << targets.str();
  if (!report.empty()) {
    std::ofstream out(report);
    out << "The engine on " << engine_threads << " thread" << (engine_threads == 1 ? "" : "s") << " ("
        << std::thread::hardware_concurrency() << " cores), the naive baseline on one; ray ceilings on the engine's threads.\n\n"
        << md.str();
    if (!out) {
      std::cerr << "vantage-bench: cannot write " << report << "\n";
      return 2;
    }
  }
  if (!plot.empty()) {
    if (grid.empty()) {
      std::cerr << "vantage-bench: --plot needs the grid of sizes (not with --smoke, --scene or --no-grid)\n";
      return 2;
    }
    Chart latency{"Update latency against objects", "objects", "ms", {}};
    Chart memory{"Engine heap against objects", "objects", "MiB", {}};
    for (int agents : {1, 3, 10}) {
      Series f{"full, " + std::to_string(agents) + " agents", {}}, i{"one object moves, " + std::to_string(agents) + " agents", {}},
          w{"an agent walks, " + std::to_string(agents) + " agents", {}},
          nv{"naive full, " + std::to_string(agents) + " agents", {}}, m{std::to_string(agents) + " agents", {}};
      for (const auto& c : grid) {
        if (c.agents != agents) continue;
        f.points.emplace_back(c.objects, c.full_ms);
        i.points.emplace_back(c.objects, c.incremental_ms);
        w.points.emplace_back(c.objects, c.walk_ms);
        if (c.naive_ms >= 0) nv.points.emplace_back(c.objects, c.naive_ms);
        m.points.emplace_back(c.objects, std::max(0.01, c.heap_mib));
      }
      latency.series.push_back(f);
      latency.series.push_back(i);
      latency.series.push_back(w);
      if (agents == 3) latency.series.push_back(nv);
      memory.series.push_back(m);
    }
    std::ofstream out(plot);
    out << svg({latency, memory});
    if (!out) {
      std::cerr << "vantage-bench: cannot write " << plot << "\n";
      return 2;
    }
  }
  return 0;
}

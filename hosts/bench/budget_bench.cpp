#include "budget_bench.hpp"

#include <iostream>
#include <thread>

#include "engine_bench.hpp"

namespace vantage::bench {
namespace {

struct BudgetRun {
  Stats first_facts;  // perception -> its first update's facts published (ms): for the budget, the cheap ones'
  Stats engine;       // the engine's own time of each perception's update (ms)
  Stats deferred;     // budget: how long each deferred pair waited from its update to its evaluation (ms)
  Stats catch_ups;    // budget: each catch-up's time (ms)
  double settle_ms = 0;  // from the last perception until nothing is owed
  std::set<std::string> facts;
};

BudgetRun run(const BuiltScene& s, const EngineOptions& options, unsigned seed, int updates, double budget, bool shared) {
  BudgetRun out;
  // Shared beliefs: the facts are then a function of the scene now, whatever the order of
  // work, and the two runs' facts can be compared once caught up. Per-agent beliefs (the
  // default) are built from the sightings evaluated, which coalesced perception changes.
  Deployment d = withoutReachability();
  d.beliefs = BeliefSetting{};
  d.beliefs->mode = shared ? BeliefSetting::Mode::Shared : BeliefSetting::Mode::PerAgent;
  auto engine = makeEngine(s, options, d);
  engine->setFrameBudget(budget);
  engine->step(0.0);
  const vantage::Diagnostics diagnostics(*engine);
  diagnostics.keepDeferredLags();
  Mover mover(s, seed);
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / 30));
  const auto start = Clock::now();
  const auto give_up = start + std::chrono::minutes(10);
  int next = 1;
  while (Clock::now() < give_up) {
    const auto arrival = start + next * period;
    if (next <= updates && Clock::now() >= arrival) {
      mover.apply(Trace::Walk, *engine);
      const auto t0 = Clock::now();
      if (budget > 0) engine->stepWithin(next / 30.0);
      else engine->step(next / 30.0);
      out.engine.samples.push_back(msSince(t0));
      out.first_facts.samples.push_back(msSince(arrival));
      ++next;
    } else if (!engine->pendingRelations().empty()) {
      const auto t0 = Clock::now();
      engine->catchUp();
      out.catch_ups.samples.push_back(msSince(t0));
    } else if (next > updates) {
      break;
    } else {
      std::this_thread::sleep_until(arrival);
    }
  }
  out.settle_ms = msSince(start + updates * period);
  for (const double lag : diagnostics.takeDeferredLags()) out.deferred.samples.push_back(1000 * lag);
  out.facts = keys(diagnostics.statedFacts());
  return out;
}

}  // namespace

bool runBudgetBench(const BuiltScene& s, const std::string& scene_name, const EngineOptions& options, unsigned seed,
                    int updates, double budget, std::ostream& md, bool header) {
  if (header)
    md << "| scene | agents / objects | engine | perception -> first facts p50 / p99 / max (ms) | its update p50 / p99 / max (ms) "
          "| deferred pairs' wait p50 / p99 / max (ms) | catch-ups: count, p50 / p99 / max (ms) | settled after the last perception (ms) |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  const BudgetRun whole = run(s, options, seed, updates, 0.0, true);
  const BudgetRun hurried = run(s, options, seed, updates, budget, true);
  const BudgetRun per_agent = run(s, options, seed, updates, budget, false);
  const std::string size = std::to_string(s.agents.size()) + " / " + std::to_string(s.objects.size() + s.furniture.size());
  for (const auto* r : {&whole, &hurried, &per_agent}) {
    const bool budgeted = r != &whole;
    const std::string how = (budgeted ? "frame budget " + fmt(1000 * budget, 0) + " ms" : std::string("every update whole")) +
                            (r == &per_agent ? ", per-agent beliefs" : ", shared beliefs");
    std::cout << scene_name << ", an agent walking at 30 Hz, " << updates << " perceptions, " << how
              << ": perception -> " << (budgeted ? "cheap facts" : "facts") << " p50 / p99 / max "
              << r->first_facts.triple() << " ms; its update " << r->engine.triple() << " ms";
    if (budgeted)
      std::cout << "; deferred pairs waited " << r->deferred.triple() << " ms (" << r->deferred.samples.size()
                << " pairs), " << r->catch_ups.samples.size() << " catch-ups of " << r->catch_ups.triple() << " ms";
    std::cout << "; settled " << fmt(r->settle_ms, 1) << " ms after the last perception\n";
    md << "| " << scene_name << " | " << size << " | " << how << " | " << r->first_facts.triple() << " | "
       << r->engine.triple() << " | " << (budgeted ? r->deferred.triple() : std::string("-")) << " | "
       << (budgeted ? std::to_string(r->catch_ups.samples.size()) + ", " + r->catch_ups.triple() : std::string("-")) << " | " << fmt(r->settle_ms, 1) << " |\n";
  }
  if (whole.facts != hurried.facts) {
    std::cerr << "vantage-bench: " << scene_name << ": caught up, the budgeted engine's facts differ from the unhurried one's\n";
    return false;
  }
  std::cout << "  caught up, both engines state the same " << whole.facts.size() << " facts\n";
  return true;
}

}  // namespace vantage::bench

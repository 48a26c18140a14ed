#include "reach_bench.hpp"

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <vector>

#include "support/reach_areas.hpp"
#include "support/reach_truth.hpp"
#include "vantage/engine.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::bench {
namespace {
using Clock = std::chrono::steady_clock;

std::string fixed(double v, int digits) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// One update's worth of on-demand queries: `?o isReachable ?v` for the Panda over targets
// spread on and above a table, timed on @p threads.
double queriesPerSecond(const std::string& urdf, unsigned threads, unsigned seed, int targets,
                        std::map<std::string, int>& mix) {
  EngineOptions options;
  options.threads = threads;
  Engine e(Deployment{}, options);
  AgentSpec panda;
  panda.id = "PANDA";
  panda.kind = EntityKind::Robot;
  panda.urdf = urdf;
  panda.pose = sdk::testing::poseAt({0, 0, 0.75});
  panda.end_effectors = {"panda_link8"};
  e.addAgent(panda);
  e.addObject({"TABLE", sdk::BoxShape{{1.0, 1.4, 0.05}}, sdk::testing::poseAt({0.6, 0, 0.725}), false});
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(0.3, 0.8), y(-0.6, 0.6), z(0.8, 1.3);
  for (int i = 0; i < targets; ++i)
    e.addObject({"T" + std::to_string(i), sdk::BoxShape{{0.04, 0.04, 0.04}}, sdk::testing::poseAt({x(rng), y(rng), z(rng)}),
                 true});
  e.step(0.0);
  AskOptions ask;
  ask.model = "PANDA";
  const auto started = Clock::now();
  const auto answers = e.ask(parseQuery("?o isReachable ?v"), ask);
  const double seconds = std::chrono::duration<double>(Clock::now() - started).count();
  for (const auto& a : answers) ++mix[a.bindings.at("?v")];
  return static_cast<double>(answers.size()) / seconds;
}
// The anthropometric families (reach_areas), with a person's body modelled by anatomy and,
// for comparison in the same run, as a robot's (contacts from the rest posture).
void workingAreas(const std::string& panda_urdf, unsigned seed, bool smoke, std::ostringstream& md) {
  using namespace core::reach_areas;
  md << "\nReachability of people on working areas from anthropometry (normal: within the elbow-grip length "
        "of the elbow at the side; maximum: within the shoulder-grip length of the shoulder; beyond: past a long arm "
        "and the tolerance), each family alone and in a furnished room:\n\n"
     << "| body model | family | context | normal: true | maximum: true (false+) | beyond: true | solves p50 / p90 / max "
        "| query ms p50 / p90 / max |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto model : {core::ReachSearch::PersonModel::RestContacts, core::ReachSearch::PersonModel::Anatomy}) {
    const char* model_name = model == core::ReachSearch::PersonModel::Anatomy ? "anatomy" : "rest contacts";
    Options options;
    options.panda_urdf = panda_urdf;
    options.seed = seed;
    options.person_model = model;
    if (smoke) {
      options.heights = {1.55, 1.95};
      options.table_gaps = {0.05, 0.2};
      options.grid = 0.1;
    }
    for (const bool seated : {false, true})
      for (const auto context : {Context::Alone, Context::Furnished}) {
        const auto outcomes = seated ? sitting(options, context) : standing(options, context);
        const auto normal = tally(outcomes, Area::Normal), maximum = tally(outcomes, Area::Maximum),
                   beyond = tally(outcomes, Area::Beyond);
        std::vector<double> solves, ms;
        for (const auto& o : outcomes) {
          if (o.area == Area::Beyond) continue;  // cheap false- answers would hide the searches' cost
          solves.push_back(o.answer.solves);
          ms.push_back(o.seconds * 1e3);
        }
        const std::string family = seated ? "sitting at a table" : "standing";
        std::cout << "reach areas, " << model_name << ", " << family << ", " << toString(context) << ": normal true "
                  << normal.reachable << "/" << normal.cases << " (" << fixed(100 * normal.recall(), 1) << "%)";
        if (seated)
          std::cout << ", maximum true " << maximum.reachable << "/" << maximum.cases << ", beyond true " << beyond.reachable
                    << "/" << beyond.cases;
        std::cout << "; solves p50 " << fixed(quantile(solves, 0.5), 0) << ", query p50 " << fixed(quantile(ms, 0.5), 2)
                  << " ms, p90 " << fixed(quantile(ms, 0.9), 2) << " ms, max " << fixed(quantile(ms, 1.0), 1) << " ms\n";
        md << "| " << model_name << " | " << family << " | " << toString(context) << " | " << normal.reachable << " / "
           << normal.cases << " (" << fixed(100 * normal.recall(), 1) << " %) | "
           << (seated ? std::to_string(maximum.reachable) + " / " + std::to_string(maximum.cases) + " (" +
                            std::to_string(maximum.false_plus) + ")"
                      : std::string("-"))
           << " | " << (seated ? std::to_string(beyond.reachable) + " / " + std::to_string(beyond.cases) : std::string("-"))
           << " | " << fixed(quantile(solves, 0.5), 0) << " / " << fixed(quantile(solves, 0.9), 0) << " / "
           << fixed(quantile(solves, 1.0), 0) << " | " << fixed(quantile(ms, 0.5), 2) << " / " << fixed(quantile(ms, 0.9), 2)
           << " / " << fixed(quantile(ms, 1.0), 1) << " |\n";
      }
  }
}
}  // namespace

ReachSearchFigures runReachSearchBench(const std::string& panda_urdf, unsigned seed, int cases, std::ostringstream& md) {
  ReachSearchFigures out;
  core::reach_truth::Options options;
  options.panda_urdf = panda_urdf;
  options.seed = seed;
  options.cases = cases;
  md << "\nReachability search on scenes with known answers (" << cases << " cases of each kind per family, seed " << seed
     << ", budget " << options.reach.max_solves << " IK runs):\n\n"
     << "| family | true found (free cases) | sealed: false+ / true | far: false- | free case query p50 / p90 / max (ms) | sealed p50 (ms) |\n"
     << "| --- | --- | --- | --- | --- | --- |\n";
  int free_cases = 0, free_true = 0;
  std::vector<double> panda_free_ms, far_us;
  for (const auto& family : core::reach_truth::standardFamilies()) {
    const auto outcomes = core::reach_truth::run(family, options);
    const auto s = core::reach_truth::summarize(outcomes);
    std::vector<double> free_ms, sealed_ms;
    for (const auto& o : outcomes) {
      if (o.expected == core::reach_truth::Expected::Reachable) free_ms.push_back(o.seconds * 1e3);
      if (o.expected == core::reach_truth::Expected::Sealed) sealed_ms.push_back(o.seconds * 1e3);
      if (o.expected == core::reach_truth::Expected::TooFar) far_us.push_back(o.seconds * 1e6);
    }
    if (!family.human) panda_free_ms.insert(panda_free_ms.end(), free_ms.begin(), free_ms.end());
    free_cases += s.free_cases;
    free_true += s.free_true;
    out.sealed_true += s.sealed_true;
    std::cout << "reach search, " << family.name << ": true " << s.free_true << "/" << s.free_cases << ", sealed false+ "
              << s.sealed_false_plus << "/" << s.sealed_cases << " (true " << s.sealed_true << "), far false- "
              << s.far_false_minus << "/" << s.far_cases << "; free query p50 " << fixed(quantile(free_ms, 0.5), 3)
              << " ms, p90 " << fixed(quantile(free_ms, 0.9), 3) << " ms; sealed p50 " << fixed(quantile(sealed_ms, 0.5), 1)
              << " ms\n";
    md << "| " << family.name << " | " << s.free_true << " / " << s.free_cases << " | " << s.sealed_false_plus << " / "
       << s.sealed_true << " of " << s.sealed_cases << " | " << s.far_false_minus << " / " << s.far_cases << " | "
       << fixed(quantile(free_ms, 0.5), 3) << " / " << fixed(quantile(free_ms, 0.9), 3) << " / "
       << fixed(quantile(free_ms, 1.0), 2) << " | " << fixed(quantile(sealed_ms, 0.5), 1) << " |\n";
  }
  workingAreas(panda_urdf, seed, cases < 10, md);
  out.recall = free_cases ? static_cast<double>(free_true) / free_cases : 0;
  out.panda_median_ms = quantile(panda_free_ms, 0.5);
  out.panda_p90_ms = quantile(panda_free_ms, 0.9);
  out.false_minus_us = quantile(far_us, 0.5);
  const int targets = cases >= 10 ? 32 : 16;
  std::map<std::string, int> mix, mix2;
  out.queries_per_s_1 = queriesPerSecond(panda_urdf, 1, seed, targets, mix);
  out.queries_per_s_2 = queriesPerSecond(panda_urdf, 2, seed, targets, mix2);
  std::string answers;
  for (const auto& [value, count] : mix) answers += (answers.empty() ? "" : ", ") + std::to_string(count) + " " + value;
  std::cout << "reach search: recall of true " << fixed(100 * out.recall, 1) << "% (" << free_true << "/" << free_cases
            << "), sealed answered true " << out.sealed_true << "; Panda free query p50 " << fixed(out.panda_median_ms, 3)
            << " ms; false- p50 " << fixed(out.false_minus_us, 2) << " us; ?o isReachable ?v over " << targets
            << " targets: " << fixed(out.queries_per_s_1, 0) << " queries/s on 1 thread, " << fixed(out.queries_per_s_2, 0)
            << " on 2 (" << fixed(out.queries_per_s_2 / out.queries_per_s_1, 2) << "x; answers " << answers
            << (mix == mix2 ? ", the same on both" : ", NOT the same on both") << ")\n";
  md << "\nRecall of true " << fixed(100 * out.recall, 1) << "% (" << free_true << " of " << free_cases
     << "); sealed targets answered true: " << out.sealed_true << "; Panda free-case query p50 "
     << fixed(out.panda_median_ms, 3) << " ms (p90 " << fixed(out.panda_p90_ms, 3) << " ms); false- p50 "
     << fixed(out.false_minus_us, 2) << " us (the geometry query). `?o isReachable ?v` over " << targets
     << " targets in one update: " << fixed(out.queries_per_s_1, 0) << " queries/s on 1 thread, "
     << fixed(out.queries_per_s_2, 0) << " on 2 (" << fixed(out.queries_per_s_2 / out.queries_per_s_1, 2)
     << "x; answers " << answers << ", the table among the targets).\n";
  return out;
}

}  // namespace vantage::bench

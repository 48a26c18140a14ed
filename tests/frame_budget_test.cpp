// Under a frame budget (Engine::stepWithin): cheap relations' facts first, the moderate and
// expensive ones' in catch-up updates, nothing dropped, and once nothing is owed the facts
// are those of an engine that evaluated every update whole (Engine::step).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>

#include "test_support.hpp"
#include "vantage/scenario.hpp"

using namespace vantage;
using namespace vantage::testing;

namespace {

// Too small for anything but the cheap relations: every deferrable pair is owed, and each
// catch-up evaluates one batch.
constexpr double kTinyBudget = 1e-9;

// Every model's facts, with when they started to hold and when they were last measured.
std::set<std::string> allFacts(const Engine& e, bool with_times = true) {
  std::set<std::string> out;
  for (const auto& m : e.models())
    for (const auto& f : e.facts(m)) {
      std::string line = m + "|" + f.subject + " " + f.predicate + " " + f.object + (f.inferred ? " (inferred)" : "");
      if (with_times) line += " since " + std::to_string(f.since) + " measured " + std::to_string(f.measured_at);
      out.insert(line);
    }
  return out;
}

EngineOptions oneThread() {
  EngineOptions o = realPlugins();
  o.threads = 1;  // batches of a fixed size: the same catch-ups on any machine
  return o;
}

Deployment budgeted(double seconds, bool shared = false) {
  Deployment d;
  d.frame_budget = seconds;
  if (shared) {
    d.beliefs = BeliefSetting{};
    d.beliefs->mode = BeliefSetting::Mode::Shared;
  }
  return d;
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

bool anyPredicate(const std::vector<FactChange>& changes, const std::string& predicate) {
  return std::any_of(changes.begin(), changes.end(), [&](const FactChange& c) { return c.fact.predicate == predicate; });
}

// Catches up until nothing is owed (bounded); returns the number of catch-up updates.
int catchUpAll(Engine& e) {
  int updates = 0;
  for (int i = 0; i < 100000 && !e.pendingRelations().empty(); ++i) {
    const auto before = e.updateCount();
    e.catchUp();
    updates += e.updateCount() > before ? 1 : 0;
  }
  REQUIRE(e.pendingRelations().empty());
  return updates;
}

// The tabletop on an engine that evaluates every update whole and on one within @p budget,
// stepped once at t = 0, with the budgeted engine's updates kept.
struct SideBySide {
  explicit SideBySide(double budget) : whole(budgeted(0), oneThread()), hurried(budgeted(budget), oneThread()) {
    hurried.subscribeUpdates([this](const FactUpdate& u) { updates.push_back(u); });
    tabletop(whole);
    tabletop(hurried);
    whole.step(0.0);
    hurried.stepWithin(0.0);
  }
  Engine whole, hurried;
  std::vector<FactUpdate> updates;
};

}  // namespace

TEST_CASE("under a budget, cheap relations' facts come first and the expensive ones' follow in catch-ups of the same update",
          "[frame_budget]") {
  SideBySide both(kTinyBudget);
  Engine& whole = both.whole;
  Engine& hurried = both.hurried;
  const std::vector<FactUpdate>& updates = both.updates;

  REQUIRE(updates.size() == 1);
  const FactUpdate first = updates[0];  // a copy: the catch-ups add to the list
  // Visibility (moderate) waits; the location relations (cheap) are there.
  CHECK(contains(first.pending, "sees"));
  CHECK(contains(first.pending, "looksAt"));
  CHECK_FALSE(contains(first.pending, "isOn"));
  CHECK_FALSE(contains(first.pending, "isLocatedAt"));
  CHECK(contains(first.relations, "isOn"));
  CHECK(contains(first.relations, "isLocatedAt"));
  CHECK_FALSE(contains(first.relations, "sees"));
  CHECK(first.catches_up == 0);
  CHECK(anyPredicate(first.changes, "isLocatedAt"));
  CHECK_FALSE(anyPredicate(first.changes, "isVisible"));
  // The robot perceives the scene: its model has what is on what at once.
  CHECK(changed(first.changes, FactChange::Op::Add, "JIDO", "CUP", "isOn", "BOOK"));
  CHECK(hurried.pendingRelations() == first.pending);

  const int catch_ups = catchUpAll(hurried);
  CHECK(catch_ups > 1);  // one batch each: the owed pairs take several
  REQUIRE(updates.size() == static_cast<std::size_t>(1 + catch_ups));
  for (std::size_t i = 1; i < updates.size(); ++i) {
    INFO("catch-up " << i);
    CHECK(updates[i].catches_up == first.number);
    CHECK(updates[i].time == 0.0);
    CHECK_FALSE(contains(updates[i].relations, "isLocatedAt"));  // nothing new for the cheap ones
  }
  CHECK(updates.back().pending.empty());
  CHECK(std::any_of(updates.begin() + 1, updates.end(), [](const FactUpdate& u) { return anyPredicate(u.changes, "isVisible"); }));
  // Achile saw the cup: his model has it on the book, as the unhurried engine's has.
  CHECK(hasFact(hurried.facts("ACHILE"), "CUP", "isOn", "BOOK"));
  CHECK(allFacts(hurried) == allFacts(whole));

  // Nothing owed: a catch-up does nothing, and makes no update.
  const auto count = hurried.updateCount();
  CHECK(hurried.catchUp().empty());
  CHECK(hurried.updateCount() == count);
}

TEST_CASE("without a budget stepWithin is step, and a budget large enough leaves nothing pending", "[frame_budget]") {
  for (const double budget : {0.0, 3600.0}) {
    DYNAMIC_SECTION("budget " << budget) {
      SideBySide both(budget);
      const Engine& whole = both.whole;
      const Engine& e = both.hurried;
      const std::vector<FactUpdate>& updates = both.updates;
      REQUIRE(updates.size() == 1);
      CHECK(updates[0].pending.empty());
      CHECK(updates[0].relations.empty());  // said only while some relation is behind
      CHECK(e.pendingRelations().empty());
      CHECK(allFacts(e) == allFacts(whole));
    }
  }
}

TEST_CASE("step, query and ask evaluate what a budget left owed", "[frame_budget]") {
  Engine whole(budgeted(0), oneThread());
  tabletop(whole);
  whole.step(0.0);

  SECTION("step") {
    Engine e(budgeted(kTinyBudget), oneThread());
    tabletop(e);
    e.stepWithin(0.0);
    REQUIRE_FALSE(e.pendingRelations().empty());
    e.step(0.0);
    CHECK(e.pendingRelations().empty());
    CHECK(allFacts(e, false) == allFacts(whole, false));
  }
  SECTION("step, after an entity with owed pairs went") {
    Engine e(budgeted(kTinyBudget), oneThread());
    Engine gone(budgeted(0), oneThread());
    tabletop(e);
    tabletop(gone);
    e.stepWithin(0.0);
    gone.step(0.0);
    REQUIRE_FALSE(e.pendingRelations().empty());
    e.remove("CUP");
    gone.remove("CUP");
    e.step(1.0);
    gone.step(1.0);
    CHECK(e.pendingRelations().empty());
    CHECK(e.failures().empty());
    CHECK(allFacts(e, false) == allFacts(gone, false));
  }
  SECTION("ask") {
    Engine e(budgeted(kTinyBudget), oneThread());
    tabletop(e);
    e.stepWithin(0.0);
    REQUIRE_FALSE(e.pendingRelations().empty());
    AskOptions in_achile;
    in_achile.model = "ACHILE";
    const auto answers = e.ask({{"CUP", "isVisible", "true"}}, in_achile);
    CHECK(answers.size() == 1);
    CHECK(e.pendingRelations().empty());
    CHECK(allFacts(e) == allFacts(whole));
  }
}

TEST_CASE("perception that arrives before the catch-up is coalesced with what was owed: nothing is dropped", "[frame_budget]") {
  // Shared beliefs: every fact is a function of the scene now, whatever the order of work.
  // (With per-agent beliefs an agent's belief depends on which sightings were evaluated, and
  // coalesced perception skips the intermediate ones, as a slower sensor would.)
  for (const unsigned seed : {1u, 2u, 3u}) {
    DYNAMIC_SECTION("seed " << seed) {
      std::mt19937 rng(seed);
      std::uniform_int_distribution<int> pick(0, 5), catch_ups(0, 2);
      Engine whole(budgeted(0, true), oneThread());
      Engine hurried(budgeted(kTinyBudget, true), oneThread());
      tabletop(whole);
      tabletop(hurried);
      whole.step(0.0);
      hurried.stepWithin(0.0);
      const std::vector<std::string> movable{"BOOK", "CUP", "CRATE", "TOY", "PEN"};
      bool removed = false;
      for (int step = 1; step <= 25; ++step) {
        const double t = 0.1 * step;
        const int what = pick(rng);
        for (Engine* e : {&whole, &hurried}) {
          std::mt19937 same(seed * 1000 + step);  // both engines get the same perception
          std::uniform_real_distribution<double> u(-0.5, 0.5);
          if (what == 0) {
            e->move("ACHILE", sdk::testing::poseAt({0.9 + 0.3 * u(same), 0.5 * u(same), 0}, {0, 0, 180 + 90 * u(same)}));
          } else if (what == 5 && !removed && step > 10) {
            e->remove("PEN");  // its owed pairs go with it
          } else {
            const std::string& id = movable[(what + step) % movable.size()];
            if (!(removed && id == "PEN")) e->move(id, sdk::testing::poseAt({u(same), 0.7 * u(same), 0.8}));
          }
        }
        if (what == 5 && !removed && step > 10) removed = true;
        whole.step(t);
        hurried.stepWithin(t);
        for (int k = catch_ups(rng); k > 0; --k) hurried.catchUp();  // sometimes not at all
      }
      catchUpAll(hurried);
      // A fact first evaluated later holds from later: the facts are equal, their times not.
      CHECK(allFacts(hurried, false) == allFacts(whole, false));
    }
  }
}

TEST_CASE("caught up before the next perception, every example scenario gives step()'s facts and times at every step",
          "[frame_budget]") {
  // Per-agent beliefs included: a sighting a catch-up evaluates counts for its update, and an
  // empty believed place counts once per perception update, as without a budget.
  int scenarios = 0;
  for (const auto& entry : std::filesystem::directory_iterator(VANTAGE_EXAMPLES_DIR)) {
    if (entry.path().extension() != ".yaml") continue;
    const Scenario scenario = loadScenario(entry.path().string());
    if (!scenario.imports.empty()) continue;
    ++scenarios;
    DYNAMIC_SECTION(entry.path().filename().string()) {
      Deployment whole_d = scenario.deployment, hurried_d = scenario.deployment;
      whole_d.frame_budget = 0.0;
      hurried_d.frame_budget = kTinyBudget;
      Engine whole(whole_d, oneThread());
      Engine hurried(hurried_d, oneThread());
      whole.apply(scenario.initialScene());
      hurried.apply(scenario.initialScene());
      int owed_steps = 0;
      for (std::size_t i = 0; i < scenario.steps.size(); ++i) {
        const ScenarioStep& s = scenario.steps[i];
        for (Engine* e : {&whole, &hurried}) {
          e->apply(s.perception);
          for (const auto& [agent, objects] : s.informs)
            for (const auto& object : objects) e->inform(agent, object);
        }
        whole.step(s.at);
        hurried.stepWithin(s.at);
        owed_steps += hurried.pendingRelations().empty() ? 0 : 1;
        catchUpAll(hurried);
        INFO("step " << i + 1 << " '" << s.label << "'");
        REQUIRE(allFacts(hurried) == allFacts(whole));
        for (const auto& agent : hurried.models()) {
          std::vector<std::string> a, b;
          for (const auto& d : whole.divergences(agent)) a.push_back(d.text());
          for (const auto& d : hurried.divergences(agent)) b.push_back(d.text());
          CHECK(a == b);
        }
      }
      CHECK(owed_steps > 0);  // the budget did defer work
    }
  }
  CHECK(scenarios >= 3);
}

TEST_CASE("the frame budget is a deployment setting, checked", "[frame_budget]") {
  TempDir dir;
  auto write = [&](const std::string& text) {
    const std::string path = dir.file("deploy.yaml");
    std::ofstream(path) << text;
    return path;
  };
  CHECK(loadDeployment(write("format: vantage-deployment/1\nscheduling:\n  frame_budget: 0.05\n")).frame_budget == 0.05);
  CHECK_FALSE(loadDeployment(write("format: vantage-deployment/1\n")).frame_budget.has_value());
  CHECK(Engine(Deployment{}, realPlugins()).frameBudget() == Deployment::kDefaultFrameBudget);
  try {
    loadDeployment(write("format: vantage-deployment/1\nscheduling:\n  frame_budget: -1\n"));
    FAIL("a negative budget was accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 3);
    CHECK(std::string(e.what()).find("scheduling.frame_budget") != std::string::npos);
  }
  try {
    loadDeployment(write("format: vantage-deployment/1\nscheduling:\n  budget: 1\n"));
    FAIL("an unknown key was accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("budget") != std::string::npos);
  }
  Engine e(Deployment{}, realPlugins());
  CHECK_THROWS_AS(e.setFrameBudget(-0.1), UsageError);
  e.setFrameBudget(0.0);
  CHECK(e.frameBudget() == 0.0);
}

TEST_CASE("catch-ups on several threads state what one unhurried thread does", "[frame_budget]") {
  EngineOptions three = realPlugins();
  three.threads = 3;
  // Shared beliefs: a catch-up left half done is coalesced with the next perception.
  Engine whole(budgeted(0, true), oneThread());
  Engine hurried(budgeted(kTinyBudget, true), three);
  tableWithScreen(whole);
  tableWithScreen(hurried);
  whole.step(0.0);
  hurried.stepWithin(0.0);
  for (int step = 1; step <= 12; ++step) {
    for (Engine* e : {&whole, &hurried}) {
      e->move("CUP", sdk::testing::poseAt({0.05 * step - 0.3, 0.1 * (step % 5) - 0.2, 0.8}));
      e->move("BOB", sdk::testing::poseAt({0.05 * step, -1.5, 0}, {0, 0, 90}));
    }
    whole.step(0.1 * step);
    hurried.stepWithin(0.1 * step);
    if (step % 3 == 0) hurried.catchUp();
    else catchUpAll(hurried);
    if (step % 3 != 0) {
      INFO("step " << step);
      CHECK(allFacts(hurried, false) == allFacts(whole, false));
    }
  }
}

TEST_CASE("the first update after a journal's recovery is whole: restored facts are not withdrawn and stated again",
          "[frame_budget]") {
  TempDir dir;
  EngineOptions o = oneThread();
  o.journal_path = dir.file("journal.db");
  std::set<std::string> before;
  {
    Engine e(budgeted(kTinyBudget), o);
    tabletop(e);
    e.stepWithin(0.0);
    catchUpAll(e);
    before = allFacts(e, false);
    REQUIRE(hasFact(e.facts("ACHILE"), "CUP", "isVisible", "true"));
  }
  Engine again(budgeted(kTinyBudget), o);
  REQUIRE(again.restoredScene());
  again.move("PEN", sdk::testing::poseAt({0.12, -0.05, 0.76}));
  const auto changes = again.stepWithin(1.0);
  CHECK(again.pendingRelations().empty());
  CHECK_FALSE(changed(changes, FactChange::Op::Remove, "ACHILE", "CUP", "isVisible", "true"));
  CHECK(hasFact(again.facts("ACHILE"), "CUP", "isVisible", "true"));
}

// Relations run in a worker process (isolation: process) and per-evaluation deadlines: a
// plugin that crashes, aborts, exits or hangs stops its relation, never the host.
#include <catch2/catch.hpp>

#include <atomic>
#include <mutex>

#include "test_support.hpp"
#include "vantage/deployment.hpp"
#include "vantage/error.hpp"

using namespace vantage;
using namespace vantage::testing;

namespace {

RelationSetting isolated(const std::string& name, std::optional<double> deadline = std::nullopt) {
  RelationSetting s;
  s.name = name;
  s.isolation = Isolation::Process;
  s.deadline = deadline;
  return s;
}

EngineOptions misbehaving() {
  EngineOptions o;
  o.plugin_paths = {VANTAGE_TEST_MISBEHAVING_DIR};
  o.default_search_path = false;
  return o;
}

Deployment deploy(std::vector<RelationSetting> settings) {
  Deployment d;
  d.file = "deploy.yaml";
  for (auto& s : settings) d.relations[s.name] = s;
  return d;
}

std::vector<FactRecord> everyModel(const Engine& e, std::vector<std::string> models = {"JIDO", "ACHILE"}) {
  std::vector<FactRecord> all;
  for (const auto& model : models) {
    auto facts = e.facts(model);
    all.insert(all.end(), facts.begin(), facts.end());
  }
  std::sort(all.begin(), all.end());
  return all;
}

const RelationInfo& info(const std::vector<RelationInfo>& relations, const std::string& name) {
  for (const auto& r : relations)
    if (r.descriptor.name == name) return r;
  FAIL("no relation " << name);
  throw std::logic_error("unreachable");
}

}  // namespace

void compare(const std::vector<FactRecord>& expected, const std::vector<FactRecord>& got, bool measurements) {
  REQUIRE(expected.size() == got.size());
  REQUIRE(expected.size() > 20);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    INFO(expected[i].model << ": " << expected[i].subject << " " << expected[i].predicate << " " << expected[i].object);
    CHECK(got[i].subject == expected[i].subject);
    CHECK(got[i].predicate == expected[i].predicate);
    CHECK(got[i].object == expected[i].object);
    if (measurements) CHECK(got[i].measurement == expected[i].measurement);
  }
}

TEST_CASE("every relation run in a worker process states what it states in the host's", "[isolation]") {
  Engine here({}, realPlugins());
  std::vector<RelationSetting> all;
  for (const auto& r : here.relations()) all.push_back(isolated(r.descriptor.name));
  Engine isolated_engine(deploy(all), realPlugins());
  for (Engine* e : {&here, &isolated_engine}) {
    tabletop(*e);
    e->step(0.0);
  }
  // The same facts with the same measurements (ratios, occluders, distances: each kind of
  // value crosses the pipe).
  compare(everyModel(here), everyModel(isolated_engine), true);
  for (Engine* e : {&here, &isolated_engine}) {
    e->move("CUP", sdk::testing::poseAt({-0.3, 0.15, 0.98}));
    e->step(1.0);
  }
  // The same facts after a change; the measurements may differ where a relation keeps state
  // between evaluations (the views visibility refines): a worker's state ends with it.
  compare(everyModel(here), everyModel(isolated_engine), false);
  for (const auto& r : isolated_engine.relations()) {
    CHECK(r.isolation == Isolation::Process);
    CHECK(r.deadline == kIsolatedDeadlineSeconds);
    CHECK(r.stopped.empty());
  }
  CHECK(isolated_engine.failures().empty());
  // On-demand relations (reachable) answer through the worker too.
  AskOptions jido;
  jido.model = "JIDO";
  const auto answers = isolated_engine.ask(parseQuery("?o isReachable ?how"), jido);
  const auto reference = here.ask(parseQuery("?o isReachable ?how"), jido);
  CHECK(answers.size() == reference.size());
  CHECK_FALSE(reference.empty());
}

TEST_CASE("a relation in a worker process evaluates on an agent's belief what it does in the host's", "[isolation][beliefs]") {
  Engine here({}, realPlugins());
  std::vector<RelationSetting> all;
  for (const auto& r : here.relations()) all.push_back(isolated(r.descriptor.name));
  Engine isolated_engine(deploy(all), realPlugins());
  for (Engine* e : {&here, &isolated_engine}) {
    tableWithScreen(*e);
    e->step(0.0);
    // The cup onto the book, behind the screen from Carol's side: her model is evaluated on
    // her belief (the cup still on the table), the others' on the scene.
    e->move("CUP", sdk::testing::poseAt({0, 0.7, 0.84}));
    e->move("PLATE", sdk::testing::poseAt({0.3, 0.7, 0.76}));
    e->step(1.0);
  }
  REQUIRE(here.perAgentBeliefs());
  const std::vector<std::string> models = {"BOB", "CAROL", "JIDO"};
  auto same = [&] { compare(everyModel(here, models), everyModel(isolated_engine, models), false); };
  same();
  CHECK(hasFact(isolated_engine.facts("CAROL"), "CUP", "isOn", "TABLE"));
  CHECK(hasFact(isolated_engine.facts("BOB"), "CUP", "isOn", "BOOK"));
  // Carol walks round the screen and sees where they are: each pair's facts, held per pair,
  // are replaced by what she sees.
  for (Engine* e : {&here, &isolated_engine}) {
    e->move("CAROL", sdk::testing::poseAt({1.4, 1.2, 0}, {0, 0, -135}));
    e->step(2.0);
  }
  same();
  CHECK(hasFact(isolated_engine.facts("CAROL"), "CUP", "isOn", "BOOK"));
  CHECK(isolated_engine.failures().empty());
}

TEST_CASE("a crash, an abort or an exit in an isolated evaluation stops the relation and the host goes on",
          "[isolation]") {
  const std::pair<const char*, const char*> cases[] = {
      {"SEGV", "its worker process ended while evaluating"},
      {"ABORT", "its worker process ended while evaluating: it crashed (signal 6"},
#ifdef VANTAGE_SANITIZED_BUILD
      {"EXIT", "its worker process ended while evaluating: it "},  // the leak checker runs at exit() and may abort
#else
      {"EXIT", "its worker process ended while evaluating: it exited with status 0"},
#endif
  };
  for (const auto& [culprit, reason] : cases) {
    INFO(culprit);
    Engine e(deploy({isolated("unruly")}), misbehaving());
    e.addAgent(robot("JIDO", {-0.9, 0, 0}));
    e.addObject(box("CUP", {0.08, 0.08, 0.1}, {0.1, -0.2, 0.84}));
    e.step(0.0);
    const auto before = e.facts("JIDO");
    REQUIRE(hasFact(before, "CUP", "isChecked", "yes"));
    e.addObject(box(culprit, {0.1, 0.1, 0.1}, {0.3, 0.3, 0.80}));
    const auto update = e.step(1.0);
    REQUIRE(e.failures().size() == 1);
    const RuntimeFailure& f = e.failures().front();
    CHECK(f.relation == "unruly");
    CHECK(f.subject == culprit);
    CHECK(f.stopped);
    CHECK_THAT(f.message, Catch::Contains(reason) && Catch::EndsWith("; the relation is stopped"));
    CHECK_THAT(info(e.relations(), "unruly").stopped, Catch::Contains(reason));
    // Its facts are withdrawn (nothing keeps them true) and said so in the update.
    CHECK_FALSE(hasFact(e.facts("JIDO"), "CUP", "isChecked", "yes"));
    CHECK(changed(update, FactChange::Op::Remove, "JIDO", "CUP", "isChecked", "yes"));
    // The host goes on; the stopped relation is not evaluated again.
    e.move("CUP", sdk::testing::poseAt({0.2, -0.2, 0.84}));
    CHECK_NOTHROW(e.step(2.0));
    CHECK(e.failures().size() == 1);
    CHECK_FALSE(hasFact(e.facts("JIDO"), "CUP", "isChecked", "yes"));
  }
}

TEST_CASE("an isolated evaluation past its deadline is killed and its relation stopped", "[isolation]") {
  Engine e(deploy({isolated("unruly", 0.5)}), misbehaving());
  e.addAgent(robot("JIDO", {-0.9, 0, 0}));
  e.addObject(box("CUP", {0.08, 0.08, 0.1}, {0.1, -0.2, 0.84}));
  e.addObject(box("LOOP", {0.1, 0.1, 0.1}, {0.3, 0.3, 0.80}));
  e.step(0.0);  // returns: the worker is killed at the deadline (the loop never ends by itself)
  REQUIRE(e.failures().size() == 1);
  CHECK(e.failures().front().subject == "LOOP");
  CHECK_THAT(e.failures().front().message, Catch::Contains("ran past its deadline of 0.5 s in its worker process"));
  CHECK_FALSE(info(e.relations(), "unruly").stopped.empty());
  CHECK(e.facts("JIDO").empty());
}

TEST_CASE("an exception in an isolated evaluation fails that pair alone, as in the host", "[isolation]") {
  Engine e(deploy({isolated("unruly")}), misbehaving());
  e.addAgent(robot("JIDO", {-0.9, 0, 0}));
  e.addObject(box("CUP", {0.08, 0.08, 0.1}, {0.1, -0.2, 0.84}));
  e.addObject(box("BOMB", {0.1, 0.1, 0.1}, {0.3, 0.3, 0.80}));
  e.addObject(box("PEN", {0.14, 0.02, 0.02}, {0.5, -0.05, 0.76}));
  e.step(0.0);
  REQUIRE(e.failures().size() == 1);
  CHECK(e.failures().front().subject == "BOMB");
  CHECK_FALSE(e.failures().front().stopped);
  CHECK_THAT(e.failures().front().message, Catch::Equals("cannot handle BOMB"));
  CHECK(info(e.relations(), "unruly").stopped.empty());
  const auto facts = e.facts("JIDO");
  CHECK(hasFact(facts, "CUP", "isChecked", "yes"));
  CHECK(hasFact(facts, "PEN", "isChecked", "yes"));
}

TEST_CASE("an in-process evaluation past its deadline is reported while it runs, then its relation stops",
          "[isolation]") {
  RelationSetting watched;
  watched.name = "unruly";
  watched.deadline = 0.3;
  EngineOptions options = misbehaving();
  std::mutex mutex;
  std::vector<std::string> reports;
  std::atomic<bool> engine_returned{false};
  std::atomic<bool> reported_while_running{false};
  options.on_hang = [&](const std::string& line) {
    std::lock_guard lock(mutex);
    reports.push_back(line);
    if (!engine_returned) reported_while_running = true;
  };
  Engine e(deploy({watched}), options);
  CHECK(info(e.relations(), "unruly").deadline == 0.3);
  CHECK(info(e.relations(), "unruly").isolation == Isolation::InProcess);
  e.addAgent(robot("JIDO", {-0.9, 0, 0}));
  e.addObject(box("CUP", {0.08, 0.08, 0.1}, {0.1, -0.2, 0.84}));
  e.step(0.0);
  REQUIRE(hasFact(e.facts("JIDO"), "CUP", "isChecked", "yes"));
  e.addObject(box("SLOW", {0.1, 0.1, 0.1}, {0.3, 0.3, 0.80}));
  e.step(1.0);  // SLOW takes 1.2 s
  engine_returned = true;
  {
    std::lock_guard lock(mutex);
    REQUIRE(reports.size() == 1);
    CHECK_THAT(reports.front(), Catch::Contains("unruly(SLOW, JIDO) has run past its deadline of 0.3 s and is still running"));
  }
  CHECK(reported_while_running);
  REQUIRE(e.failures().size() == 1);
  CHECK(e.failures().front().stopped);
  CHECK_THAT(e.failures().front().message, Catch::Contains("past its deadline of 0.3 s"));
  CHECK_THAT(info(e.relations(), "unruly").stopped, Catch::StartsWith("an evaluation took 1."));
  CHECK_FALSE(hasFact(e.facts("JIDO"), "CUP", "isChecked", "yes"));
  e.move("SLOW", sdk::testing::poseAt({0.4, 0.3, 0.80}));
  e.step(2.0);  // not scheduled again: no second 1.2 s, no second report
  CHECK(e.failures().size() == 1);
  std::lock_guard lock(mutex);
  CHECK(reports.size() == 1);
}

TEST_CASE("an evaluation within its deadline is not reported", "[isolation]") {
  RelationSetting watched;
  watched.name = "unruly";
  watched.deadline = 5.0;
  EngineOptions options = misbehaving();
  std::atomic<int> reports{0};
  options.on_hang = [&](const std::string&) { ++reports; };
  Engine e(deploy({watched}), options);
  e.addAgent(robot("JIDO", {-0.9, 0, 0}));
  e.addObject(box("SLOW", {0.1, 0.1, 0.1}, {0.3, 0.3, 0.80}));
  e.step(0.0);
  CHECK(hasFact(e.facts("JIDO"), "SLOW", "isChecked", "yes"));
  CHECK(e.failures().empty());
  CHECK(reports == 0);
  CHECK(info(e.relations(), "unruly").stopped.empty());
}

// The embedded knowledge base: models, rules and truth maintenance.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <map>
#include <memory>
#include <random>
#include <set>

#include "knowledge/knowledge_base.hpp"
#include "test_support.hpp"

using namespace vantage;
using vantage::core::BaseChange;
using vantage::core::KnowledgeBase;

namespace {
BaseChange add(std::string s, std::string p, std::string o, std::string model = "") {
  return {BaseChange::Op::Add, {std::move(s), std::move(p), std::move(o), std::move(model), {}}, "test"};
}
BaseChange del(std::string s, std::string p, std::string o, std::string model = "") {
  return {BaseChange::Op::Remove, {std::move(s), std::move(p), std::move(o), std::move(model), {}}, "test"};
}
const std::vector<std::string> kAgents{"ACHILE", "JIDO"};
using vantage::testing::changed;
using vantage::testing::hasFact;

// A knowledge base told @p stated (facts by store) in one update: the closure from scratch.
std::unique_ptr<KnowledgeBase> closedFromScratch(const std::vector<Rule>& rules,
                                                 const std::map<std::string, std::set<std::array<std::string, 3>>>& stated) {
  auto fresh = std::make_unique<KnowledgeBase>(rules);
  std::vector<BaseChange> all;
  for (const auto& [model, facts] : stated)
    for (const auto& t : facts) all.push_back(add(t[0], t[1], t[2], model));
  fresh->apply(all, kAgents, 0);
  return fresh;
}
}  // namespace

TEST_CASE("shared facts appear in every model, agent facts in their own", "[kb]") {
  KnowledgeBase kb(builtinRules());
  kb.apply({add("CUP", "isOn", "TABLE"), add("CUP", "isNear", "ACHILE", "ACHILE")}, kAgents, 0);
  CHECK(hasFact(kb.facts("JIDO"), "CUP", "isOn", "TABLE"));
  CHECK(hasFact(kb.facts("ACHILE"), "CUP", "isOn", "TABLE"));
  CHECK(hasFact(kb.facts("ACHILE"), "CUP", "isNear", "ACHILE"));
  CHECK_FALSE(hasFact(kb.facts("JIDO"), "CUP", "isNear", "ACHILE"));
}

TEST_CASE("contains is the inverse of isIn, and goes when isIn goes", "[kb]") {
  KnowledgeBase kb(builtinRules());
  auto changes = kb.apply({add("TOY", "isIn", "CRATE")}, kAgents, 0);
  CHECK(changed(changes, FactChange::Op::Add, "JIDO", "CRATE", "contains", "TOY"));
  for (const auto& f : kb.facts("JIDO"))
    if (f.predicate == "contains") {
      CHECK(f.inferred);
      CHECK(f.source == "contains");
      CHECK(f.premises == std::vector<std::string>{"TOY isIn CRATE"});
    }
  changes = kb.apply({del("TOY", "isIn", "CRATE")}, kAgents, 1);
  CHECK(changed(changes, FactChange::Op::Remove, "JIDO", "CRATE", "contains", "TOY"));
  CHECK(kb.facts("JIDO").empty());
}

TEST_CASE("isNextTo is symmetric", "[kb]") {
  KnowledgeBase kb(builtinRules());
  kb.apply({add("BOOK", "isNextTo", "CUP")}, kAgents, 0);
  CHECK(hasFact(kb.facts("ACHILE"), "CUP", "isNextTo", "BOOK"));
  kb.apply({del("BOOK", "isNextTo", "CUP")}, kAgents, 1);
  CHECK(kb.facts("ACHILE").empty());
}

TEST_CASE("focusesOn holds while both looksAt and pointsAt hold, in that agent's model", "[kb]") {
  KnowledgeBase kb(builtinRules());
  kb.apply({add("ACHILE", "looksAt", "CUP", "ACHILE")}, kAgents, 0);
  CHECK_FALSE(hasFact(kb.facts("ACHILE"), "ACHILE", "focusesOn", "CUP"));
  kb.apply({add("ACHILE", "pointsAt", "CUP", "ACHILE"), add("ACHILE", "pointsAt", "BOOK", "ACHILE")}, kAgents, 1);
  CHECK(hasFact(kb.facts("ACHILE"), "ACHILE", "focusesOn", "CUP"));
  CHECK_FALSE(hasFact(kb.facts("ACHILE"), "ACHILE", "focusesOn", "BOOK"));  // the join needs the same ?o
  CHECK_FALSE(hasFact(kb.facts("JIDO"), "ACHILE", "focusesOn", "CUP"));
  auto changes = kb.apply({del("ACHILE", "looksAt", "CUP", "ACHILE")}, kAgents, 2);
  CHECK(changed(changes, FactChange::Op::Remove, "ACHILE", "ACHILE", "focusesOn", "CUP"));
}

TEST_CASE("a cascade of rules is retracted in one step", "[kb]") {
  auto rules = builtinRules();
  rules.push_back(parseRule("above", "?a isOn ?b, ?b isOn ?c -> ?a isAbove ?c"));
  rules.push_back(parseRule("below", "?a isAbove ?b -> ?b isBelow ?a"));
  KnowledgeBase kb(rules);
  kb.apply({add("CUP", "isOn", "BOOK"), add("BOOK", "isOn", "TABLE")}, kAgents, 0);
  CHECK(hasFact(kb.facts("JIDO"), "CUP", "isAbove", "TABLE"));
  CHECK(hasFact(kb.facts("JIDO"), "TABLE", "isBelow", "CUP"));
  const auto changes = kb.apply({del("BOOK", "isOn", "TABLE")}, kAgents, 1);
  CHECK(changed(changes, FactChange::Op::Remove, "JIDO", "BOOK", "isOn", "TABLE"));
  CHECK(changed(changes, FactChange::Op::Remove, "JIDO", "CUP", "isAbove", "TABLE"));
  CHECK(changed(changes, FactChange::Op::Remove, "JIDO", "TABLE", "isBelow", "CUP"));
  CHECK(kb.facts("JIDO").size() == 1);
  // Removals come before additions in a batch.
  const auto mixed = kb.apply({del("CUP", "isOn", "BOOK"), add("CUP", "isOn", "TABLE")}, kAgents, 2);
  REQUIRE(mixed.size() >= 2);
  CHECK(mixed.front().op == FactChange::Op::Remove);
  CHECK(mixed.back().op == FactChange::Op::Add);
}

TEST_CASE("a fact derived two ways stays while one derivation remains", "[kb]") {
  auto rules = builtinRules();
  rules.push_back(parseRule("tidy1", "?a isIn ?b -> ?a isTidy yes"));
  rules.push_back(parseRule("tidy2", "?a isOn ?b -> ?a isTidy yes"));
  KnowledgeBase kb(rules);
  kb.apply({add("PEN", "isIn", "CUP"), add("PEN", "isOn", "DESK")}, kAgents, 0);
  kb.apply({del("PEN", "isIn", "CUP")}, kAgents, 1);
  CHECK(hasFact(kb.facts("JIDO"), "PEN", "isTidy", "yes"));
  kb.apply({del("PEN", "isOn", "DESK")}, kAgents, 2);
  CHECK_FALSE(hasFact(kb.facts("JIDO"), "PEN", "isTidy", "yes"));
}

TEST_CASE("cycles of rules terminate and their facts go with the premise", "[kb]") {
  std::vector<Rule> rules{parseRule("p2q", "?a p ?b -> ?b q ?a"), parseRule("q2p", "?a q ?b -> ?b p ?a"),
                          parseRule("trans", "?a p ?b, ?b p ?c -> ?a p ?c")};
  KnowledgeBase kb(rules);
  kb.apply({add("X", "p", "Y"), add("Y", "p", "Z"), add("Z", "p", "X")}, kAgents, 0);
  CHECK(hasFact(kb.facts("JIDO"), "X", "p", "X"));  // around the cycle
  CHECK(hasFact(kb.facts("JIDO"), "X", "q", "Z"));
  kb.apply({del("X", "p", "Y"), del("Y", "p", "Z"), del("Z", "p", "X")}, kAgents, 1);
  CHECK(kb.facts("JIDO").empty());
}

TEST_CASE("a derived fact keeps its since time while it holds", "[kb]") {
  KnowledgeBase kb(builtinRules());
  kb.apply({add("TOY", "isIn", "CRATE")}, kAgents, 1.0);
  kb.apply({add("CUP", "isOn", "TABLE")}, kAgents, 2.0);
  for (const auto& f : kb.facts("JIDO")) {
    if (f.predicate == "contains") CHECK(f.since == 1.0);
    if (f.predicate == "isOn") CHECK(f.since == 2.0);
  }
}

TEST_CASE("rule syntax errors say what is wrong", "[kb]") {
  CHECK_THROWS_WITH(parseRule("r", "?a isIn ?b"), Catch::Contains("'->'"));
  CHECK_THROWS_WITH(parseRule("r", "?a isIn -> ?b contains ?a"), Catch::Contains("three terms"));
  CHECK_THROWS_WITH(parseRule("r", "?a isIn ?b -> ?c contains ?a"), Catch::Contains("?c is not bound"));
  CHECK_THROWS_WITH(parseRule("r", "?a ?p ?b -> ?b p ?a"), Catch::Contains("predicate must be a name"));
}

TEST_CASE("models kept up to date change by change equal models closed from scratch", "[kb]") {
  // Facts no rule reads or derives (isVisible, isOn) go straight into the models; the others
  // re-close them. Over a seeded random run, both must give what one closure of the final
  // statements gives, in every model, with every fact's change reported once.
  std::vector<Rule> rules = builtinRules();
  rules.push_back(parseRule("seen", "?o isVisible true -> ?self sees ?o"));
  KnowledgeBase kb(rules);
  std::mt19937 rng(5);
  const std::vector<std::string> things{"CUP", "BOOK", "BOX", "TABLE"};
  const std::vector<std::string> predicates{"isOn", "isNear", "isVisible", "isIn", "isNextTo", "looksAt", "pointsAt"};
  const std::vector<std::string> models{"", "ACHILE", "JIDO"};
  std::map<std::string, std::set<std::array<std::string, 3>>> stated;
  std::map<std::string, std::set<std::string>> shown;  // what the reported changes say each model holds
  std::map<std::string, std::map<std::array<std::string, 3>, int>> measured;  // last measurement step stated
  auto pick = [&](const auto& v) { return v[std::uniform_int_distribution<std::size_t>(0, v.size() - 1)(rng)]; };
  for (int step = 0; step < 300; ++step) {
    std::vector<BaseChange> changes;
    for (int k = 0; k < 3; ++k) {
      const std::string p = pick(predicates), model = pick(models);
      const std::string s = p == "looksAt" || p == "pointsAt" ? pick(kAgents) : pick(things);
      const std::string o = p == "isVisible" ? "true" : pick(things);
      if (s == o) continue;
      const std::array<std::string, 3> t{s, p, o};
      auto& facts = stated[model];
      const bool drop = facts.count(t) != 0;
      if (std::any_of(changes.begin(), changes.end(), [&](const BaseChange& c) {
            return c.fact.model == model && c.fact.subject == s && c.fact.predicate == p && c.fact.object == o;
          }))
        continue;
      if (drop && step % 3 == 0) {
        // A new measurement of a fact that still holds: no change of truth, none reported.
        BaseChange update = add(s, p, o, model);
        update.op = BaseChange::Op::Update;
        update.fact.measurement = {{"step", static_cast<double>(step)}};
        measured[model][t] = step;
        changes.push_back(update);
        continue;
      }
      changes.push_back(drop ? del(s, p, o, model) : add(s, p, o, model));
      if (drop) facts.erase(t);
      else facts.insert(t);
      measured[model].erase(t);
    }
    for (const auto& c : kb.apply(changes, kAgents, step)) {
      const std::string key = c.fact.subject + " " + c.fact.predicate + " " + c.fact.object;
      INFO("step " << step << ": " << key);
      if (c.op == FactChange::Op::Add) CHECK(shown[c.fact.model].insert(key).second);
      else CHECK(shown[c.fact.model].erase(key) == 1);
    }
  }
  const auto fresh_kb = closedFromScratch(rules, stated);
  const KnowledgeBase& fresh = *fresh_kb;
  for (const auto& agent : kAgents) {
    std::set<std::string> want, got;
    for (const auto& f : fresh.facts(agent)) want.insert(f.subject + " " + f.predicate + " " + f.object + (f.inferred ? " (inferred)" : ""));
    for (const auto& f : kb.facts(agent)) got.insert(f.subject + " " + f.predicate + " " + f.object + (f.inferred ? " (inferred)" : ""));
    INFO(agent);
    CHECK(got == want);
    std::set<std::string> plain;
    for (const auto& f : fresh.facts(agent)) plain.insert(f.subject + " " + f.predicate + " " + f.object);
    CHECK(shown[agent] == plain);
    // Each stated fact carries its latest measurement (the agent's own statement first).
    for (const auto& f : kb.facts(agent)) {
      if (f.inferred) continue;
      const std::array<std::string, 3> t{f.subject, f.predicate, f.object};
      const std::string& store = stated[agent].count(t) ? agent : std::string();
      const auto m = measured[store].find(t);
      INFO(agent << ": " << f.subject << " " << f.predicate << " " << f.object);
      if (m == measured[store].end()) CHECK(f.measurement.empty());
      else CHECK(f.measurement == sdk::Measurement{{"step", static_cast<double>(m->second)}});
    }
  }
}

TEST_CASE("delete and re-derive: after every change the models equal a fresh closure, recursive rules too", "[kb]") {
  // Transitive isIn derives facts of a predicate that is also stated, over cycles; a cascade
  // (contains -> holds) and a join (focusesOn) ride on top. After every step each model must
  // equal one closure of the statements so far, every inferred fact's premises must hold in
  // it, and a fact that held on must keep its since time.
  std::vector<Rule> rules = builtinRules();
  rules.push_back(parseRule("isIn_transitive", "?a isIn ?b, ?b isIn ?c -> ?a isIn ?c"));
  rules.push_back(parseRule("holds", "?b contains ?a -> ?b holds ?a"));
  rules.push_back(parseRule("nearby", "?a isNextTo ?b, ?b isNextTo ?c -> ?a isNear ?c"));
  KnowledgeBase kb(rules);
  std::mt19937 rng(11);
  const std::vector<std::string> things{"CUP", "BOOK", "BOX", "CRATE", "SHELF"};
  const std::vector<std::string> predicates{"isIn", "isIn", "isNextTo", "looksAt", "pointsAt", "contains"};
  const std::vector<std::string> models{"", "ACHILE", "JIDO"};
  std::map<std::string, std::set<std::array<std::string, 3>>> stated;
  std::map<std::string, std::map<std::string, double>> since;  // by model: fact -> since, as last seen
  auto pick = [&](const auto& v) { return v[std::uniform_int_distribution<std::size_t>(0, v.size() - 1)(rng)]; };
  auto text = [](const FactRecord& f) { return f.subject + " " + f.predicate + " " + f.object; };
  for (int step = 1; step <= 250; ++step) {
    std::vector<BaseChange> changes;
    std::set<std::tuple<std::string, std::string, std::string, std::string>> seen;
    for (int k = 0; k < 4; ++k) {
      const std::string p = pick(predicates), model = pick(models);
      const std::string s = p == "looksAt" || p == "pointsAt" ? pick(kAgents) : pick(things);
      const std::string o = pick(things);
      if (s == o || !seen.insert({model, s, p, o}).second) continue;
      const std::array<std::string, 3> t{s, p, o};
      const bool drop = stated[model].count(t) != 0;
      changes.push_back(drop ? del(s, p, o, model) : add(s, p, o, model));
      if (drop) stated[model].erase(t);
      else stated[model].insert(t);
    }
    kb.apply(changes, kAgents, step);
    const auto fresh = closedFromScratch(rules, stated);
    for (const auto& agent : kAgents) {
      INFO("step " << step << ", model " << agent);
      std::set<std::string> want, got, holding;
      for (const auto& f : fresh->facts(agent)) want.insert(text(f) + (f.inferred ? " (inferred)" : ""));
      const auto facts = kb.facts(agent);
      for (const auto& f : facts) {
        got.insert(text(f) + (f.inferred ? " (inferred)" : ""));
        holding.insert(text(f));
      }
      REQUIRE(got == want);
      std::map<std::string, double> now;
      for (const auto& f : facts) {
        INFO(text(f));
        if (f.inferred) {
          CHECK_FALSE(f.premises.empty());
          for (const auto& premise : f.premises) CHECK(holding.count(premise) == 1);
        }
        if (auto before = since[agent].find(text(f) + (f.inferred ? "+" : "")); before != since[agent].end())
          CHECK(f.since == before->second);
        else
          CHECK(f.since == step);
        now[text(f) + (f.inferred ? "+" : "")] = f.since;
      }
      since[agent] = std::move(now);
    }
  }
}

TEST_CASE("history keeps ended periods for keep_seconds of scene time, at most keep_periods, and what holds now",
          "[kb][history]") {
  KnowledgeBase kb(builtinRules());
  HistoryRetention retention;
  retention.keep_seconds = 10;
  kb.setRetention(retention);
  kb.apply({add("TABLE", "isNextTo", "SHELF")}, kAgents, 0);  // holds throughout
  // CUP goes on and off the table every second for 100 s: 50 ended periods.
  for (int t = 1; t <= 100; ++t)
    kb.apply({t % 2 ? add("CUP", "isOn", "TABLE") : del("CUP", "isOn", "TABLE")}, kAgents, t);
  // Only the periods that ended within the last 10 s are left (ended at 92, 94, ..., 100).
  CHECK(kb.endedPeriods() == 5 * kAgents.size());
  REQUIRE(kb.historyKeptFrom());
  CHECK(*kb.historyKeptFrom() == 90);
  const auto periods = kb.history("JIDO", {"CUP", "isOn", "TABLE"});
  REQUIRE(periods.size() == 5);
  CHECK(periods.front().from == 91);
  // What held throughout is kept however old: it has not ended.
  CHECK(hasFact(kb.factsAt("JIDO", 95), "TABLE", "isNextTo", "SHELF"));
  CHECK(hasFact(kb.factsAt("JIDO", 95), "CUP", "isOn", "TABLE"));
  CHECK_FALSE(hasFact(kb.factsAt("JIDO", 96), "CUP", "isOn", "TABLE"));
  CHECK(kb.history("JIDO", {"TABLE", "isNextTo", "SHELF"}).front().from == 0);

  // A count bound: the oldest ended periods go first, whatever their age.
  retention.keep_seconds = 1e9;
  retention.keep_periods = 4;
  KnowledgeBase counted(builtinRules());
  counted.setRetention(retention);
  for (int t = 1; t <= 40; ++t)
    counted.apply({t % 2 ? add("CUP", "isOn", "TABLE") : del("CUP", "isOn", "TABLE")}, {"JIDO"}, t);
  CHECK(counted.endedPeriods() == 4);
  CHECK(*counted.historyKeptFrom() == 32);
  CHECK(counted.history("JIDO", {"CUP", "isOn", "TABLE"}).front().from == 33);

  // Restored from a journal, the same bound holds.
  KnowledgeBase unbounded(builtinRules());
  std::vector<FactChange> all;
  for (int t = 1; t <= 40; ++t) {
    auto changes = unbounded.apply({t % 2 ? add("CUP", "isOn", "TABLE") : del("CUP", "isOn", "TABLE")}, {"JIDO"}, t);
    all.insert(all.end(), changes.begin(), changes.end());
  }
  CHECK_FALSE(unbounded.historyKeptFrom());
  CHECK(unbounded.endedPeriods() == 20);
  KnowledgeBase restored(builtinRules());
  restored.setRetention(retention);
  restored.restore(all);
  CHECK(restored.endedPeriods() == 4);
  CHECK(*restored.historyKeptFrom() == 32);
}

// Pattern queries, subscriptions and history, over the knowledge base and through the engine.
#include <catch2/catch.hpp>

#include "knowledge/knowledge_base.hpp"
#include "test_support.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
using vantage::core::BaseChange;
using vantage::core::KnowledgeBase;
using Op = FactChange::Op;

namespace {
FactRecord fact(std::string s, std::string p, std::string o, std::string model = "JIDO") {
  return testing::fact(std::move(s), std::move(p), std::move(o), std::move(model));
}

std::vector<FactRecord> table() {
  return {fact("CUP", "isOn", "TABLE"),       fact("BOOK", "isOn", "TABLE"),   fact("TOY", "isIn", "CRATE"),
          fact("CRATE", "isOn", "TABLE"),     fact("CUP", "isVisible", "true"), fact("BOOK", "isVisible", "false"),
          fact("CRATE", "isVisible", "true"), fact("CUP", "isNextTo", "BOOK")};
}

std::vector<std::string> values(const std::vector<QueryAnswer>& answers, const std::string& var) {
  std::vector<std::string> out;
  for (const auto& a : answers) out.push_back(a.bindings.at(var));
  return out;
}

BaseChange add(std::string s, std::string p, std::string o, std::string model = "") {
  return {BaseChange::Op::Add, {std::move(s), std::move(p), std::move(o), std::move(model), {}}, "test"};
}
BaseChange del(std::string s, std::string p, std::string o, std::string model = "") {
  return {BaseChange::Op::Remove, {std::move(s), std::move(p), std::move(o), std::move(model), {}}, "test"};
}
const std::vector<std::string> kAgents{"ACHILE", "JIDO"};

std::string scenarioPath(const std::string& name) { return std::string(VANTAGE_EXAMPLES_DIR) + "/" + name; }
}  // namespace

TEST_CASE("a one-pattern query binds its variable to every match", "[query]") {
  const auto answers = matchQuery(parseQuery("?o isOn TABLE"), "JIDO", table());
  CHECK(values(answers, "?o") == std::vector<std::string>{"BOOK", "CRATE", "CUP"});
  REQUIRE(answers.size() == 3);
  CHECK(answers[0].model == "JIDO");
  REQUIRE(answers[0].facts.size() == 1);
  CHECK(answers[0].facts[0].subject == "BOOK");
}

TEST_CASE("a join keeps only the bindings every pattern agrees on", "[query]") {
  // Visible things on the table: CUP and CRATE, not the hidden BOOK.
  const auto answers = matchQuery(parseQuery("?o isOn TABLE, ?o isVisible true"), "JIDO", table());
  CHECK(values(answers, "?o") == std::vector<std::string>{"CRATE", "CUP"});
  for (const auto& a : answers) CHECK(a.facts.size() == 2);
  // Three patterns, three variables: what is in something that is on something.
  const auto chain = matchQuery(parseQuery("?x isIn ?c, ?c isOn ?s, ?c isVisible ?v"), "JIDO", table());
  REQUIRE(chain.size() == 1);
  CHECK(chain[0].bindings == Bindings{{"?c", "CRATE"}, {"?s", "TABLE"}, {"?v", "true"}, {"?x", "TOY"}});
}

TEST_CASE("a variable predicate asks what is known about a thing", "[query]") {
  const auto answers = matchQuery(parseQuery("CUP ?p ?o"), "JIDO", table());
  CHECK(values(answers, "?p") == std::vector<std::string>{"isNextTo", "isOn", "isVisible"});
  // The same variable twice must take the same value: nothing is on itself here.
  CHECK(matchQuery(parseQuery("?a isOn ?a"), "JIDO", table()).empty());
}

TEST_CASE("a query without variables is a yes or no question", "[query]") {
  const auto yes = matchQuery(parseQuery("CUP isOn TABLE"), "JIDO", table());
  REQUIRE(yes.size() == 1);
  CHECK(yes[0].bindings.empty());
  CHECK(matchQuery(parseQuery("CUP isOn CRATE"), "JIDO", table()).empty());
}

TEST_CASE("?self in a query is the agent whose model is matched", "[query]") {
  std::vector<FactRecord> facts{fact("JIDO", "looksAt", "CUP"), fact("ACHILE", "looksAt", "BOOK")};
  const auto answers = matchQuery(parseQuery("?self looksAt ?o"), "JIDO", facts);
  CHECK(values(answers, "?o") == std::vector<std::string>{"CUP"});
  CHECK_FALSE(answers[0].bindings.count("?self"));
}

TEST_CASE("query syntax errors say which pattern is wrong", "[query]") {
  CHECK_THROWS_WITH(parseQuery(""), Catch::Contains("empty"));
  CHECK_THROWS_WITH(parseQuery("?o isOn"), Catch::Contains("'?o isOn' is not a pattern of three terms"));
  CHECK_THROWS_WITH(parseQuery("?o isOn TABLE, ?o"), Catch::Contains("'?o'"));
  CHECK_THROWS_WITH(parseQuery("? isOn TABLE"), Catch::Contains("needs a name"));
}

TEST_CASE("a rule with ?self derives facts about the model's own agent", "[kb][rules]") {
  auto rules = builtinRules();
  rules.push_back(parseRule("sees", "?o isVisible true -> ?self sees ?o"));
  KnowledgeBase kb(rules);
  kb.apply({add("CUP", "isVisible", "true", "ACHILE"), add("CUP", "isVisible", "false", "JIDO")}, kAgents, 0);
  CHECK(testing::hasFact(kb.facts("ACHILE"), "ACHILE", "sees", "CUP"));
  CHECK_FALSE(testing::hasFact(kb.facts("JIDO"), "JIDO", "sees", "CUP"));
  CHECK_FALSE(testing::hasFact(kb.facts("JIDO"), "ACHILE", "sees", "CUP"));
  kb.apply({del("CUP", "isVisible", "true", "ACHILE"), add("CUP", "isVisible", "false", "ACHILE")}, kAgents, 1);
  CHECK_FALSE(testing::hasFact(kb.facts("ACHILE"), "ACHILE", "sees", "CUP"));
}

TEST_CASE("history answers what held at a time and since when", "[kb][history]") {
  KnowledgeBase kb(builtinRules());
  kb.apply({add("ACHILE", "pointsAt", "CUP", "ACHILE")}, kAgents, 1.0);
  kb.apply({del("ACHILE", "pointsAt", "CUP", "ACHILE"), add("ACHILE", "pointsAt", "BOOK", "ACHILE")}, kAgents, 3.0);
  kb.apply({del("ACHILE", "pointsAt", "BOOK", "ACHILE")}, kAgents, 4.0);
  auto pointedAt = [&](double t) {
    return values(matchQuery(parseQuery("ACHILE pointsAt ?o"), "ACHILE", kb.factsAt("ACHILE", t)), "?o");
  };
  CHECK(pointedAt(0.5).empty());                                 // before anything
  CHECK(pointedAt(1.0) == std::vector<std::string>{"CUP"});      // at a step: after its update
  CHECK(pointedAt(2.0) == std::vector<std::string>{"CUP"});      // between steps
  CHECK(pointedAt(3.0) == std::vector<std::string>{"BOOK"});     // the change at 3 has happened
  CHECK(pointedAt(3.999) == std::vector<std::string>{"BOOK"});
  CHECK(pointedAt(4.0).empty());
  const auto periods = kb.history("ACHILE", {"ACHILE", "pointsAt", "?o"});
  REQUIRE(periods.size() == 2);
  CHECK(periods[0].fact.object == "CUP");
  CHECK(periods[0].from == 1.0);
  CHECK(periods[0].to == 3.0);
  CHECK(periods[1].fact.object == "BOOK");
  CHECK(periods[1].to == 4.0);
  CHECK(kb.history("JIDO", {"ACHILE", "pointsAt", "?o"}).empty());  // another model
}

TEST_CASE("a fact that comes back has two periods and a new since", "[kb][history]") {
  KnowledgeBase kb(builtinRules());
  kb.apply({add("CUP", "isOn", "TABLE")}, kAgents, 0.0);
  kb.apply({del("CUP", "isOn", "TABLE")}, kAgents, 1.0);
  kb.apply({add("CUP", "isOn", "TABLE")}, kAgents, 2.5);
  const auto periods = kb.history("JIDO", {"CUP", "isOn", "TABLE"});
  REQUIRE(periods.size() == 2);
  CHECK(periods[0].to == 1.0);
  CHECK(periods[1].from == 2.5);
  CHECK_FALSE(periods[1].to);
  CHECK(kb.facts("JIDO").front().since == 2.5);
  // The inferred contains/isNextTo-like facts keep their own history too.
  kb.apply({add("TOY", "isIn", "CUP")}, kAgents, 3.0);
  CHECK(kb.history("ACHILE", {"CUP", "contains", "?x"}).size() == 1);
}

TEST_CASE("engine: queries join over a model and name it", "[query][engine]") {
  ScenarioReplay replay(loadScenario(scenarioPath("tabletop.yaml")), testing::realPlugins());
  replay.run(0);
  Engine& e = replay.engine();
  AskOptions jido;
  jido.model = "JIDO";
  const auto near = e.ask(parseQuery("?o isOn TABLE, ?o isNear JIDO"), jido);
  CHECK(values(near, "?o") == std::vector<std::string>{"BOWL", "CRATE"});  // not the BOOK, which is far
  const auto all = e.ask(parseQuery("?o isOn TABLE, ?o isNear ?self"));
  std::set<std::string> models;
  for (const auto& a : all) models.insert(a.model);
  CHECK(models == std::set<std::string>{"ACHILE", "JIDO"});
  AskOptions nobody;
  nobody.model = "NOBODY";
  CHECK_THROWS_WITH(e.ask(parseQuery("?o isOn TABLE"), nobody), Catch::Contains("no model 'NOBODY'"));
}

TEST_CASE("engine: a query computes the on-demand relation it needs", "[query][engine][reach]") {
  ScenarioReplay replay(loadScenario(scenarioPath("paper_fig6.yaml")), testing::realPlugins());
  replay.run(0);  // 6.1: no reachability asked yet
  Engine& e = replay.engine();
  CHECK(e.ask(parseQuery("?o isReachable ?v"), {"ACHILE", std::nullopt, false, {}}).empty());
  std::vector<FactChange> heard;
  e.subscribe([&](const FactChange& c) { heard.push_back(c); });
  AskOptions achile;
  achile.model = "ACHILE";
  const auto answers = e.ask(parseQuery("SMALL_GREY_BOX isReachable ?v"), achile);
  REQUIRE(answers.size() == 1);
  CHECK(answers[0].bindings.at("?v") == "true");
  // Only the pair the query named was evaluated, for that agent only.
  CHECK(heard.size() == 1);
  CHECK(testing::changed(heard, Op::Add, "ACHILE", "SMALL_GREY_BOX", "isReachable", "true"));
  CHECK(e.ask(parseQuery("?o isReachable ?v"), {"JIDO", std::nullopt, false, {}}).empty());
  // A query over every object evaluates every pair of that model.
  const auto every = e.ask(parseQuery("?o isReachable ?v"), achile);
  CHECK(every.size() == 5);
}

TEST_CASE("engine: a subscription sees exactly the adds and removes of its pattern", "[query][engine][subscribe]") {
  ScenarioReplay replay(loadScenario(scenarioPath("tabletop.yaml")), testing::realPlugins());
  Engine& e = replay.engine();
  std::vector<AnswerChange> on_book, stacked;
  e.subscribe(parseQuery("?x isOn BOOK"), "ACHILE", [&](const AnswerChange& c) { on_book.push_back(c); });
  e.subscribe(parseQuery("?x isOn ?y, ?y isOn TABLE"), "", [&](const AnswerChange& c) { stacked.push_back(c); });
  std::vector<FactChange> everything;
  e.subscribe([&](const FactChange& c) { everything.push_back(c); });
  for (std::size_t i = 0; i < replay.size(); ++i) {
    on_book.clear();
    stacked.clear();
    everything.clear();
    replay.run(i);
    // Exactly the changes of ACHILE's model that match ?x isOn BOOK.
    std::vector<std::pair<Op, std::string>> expected, got;
    for (const auto& c : everything)
      if (c.fact.model == "ACHILE" && c.fact.predicate == "isOn" && c.fact.object == "BOOK")
        expected.emplace_back(c.op, c.fact.subject);
    for (const auto& c : on_book) {
      CHECK(c.answer.model == "ACHILE");
      got.emplace_back(c.op, c.answer.bindings.at("?x"));
    }
    CHECK(got == expected);
    if (i == 1) {  // the cup onto the book: one new answer of the join per model
      REQUIRE(stacked.size() == 2);
      for (const auto& c : stacked) {
        CHECK(c.op == Op::Add);
        CHECK(c.answer.bindings == Bindings{{"?x", "CUP"}, {"?y", "BOOK"}});
      }
    }
    if (i == 3) {  // the cup beside the book again: the answer goes
      REQUIRE(stacked.size() == 2);
      for (const auto& c : stacked) CHECK(c.op == Op::Remove);
    }
  }
}

TEST_CASE("engine: history at and between steps of a scenario", "[query][engine][history]") {
  ScenarioReplay replay(loadScenario(scenarioPath("paper_fig5.yaml")), testing::realPlugins());
  replay.runAll();
  Engine& e = replay.engine();
  // The pink box was lifted away at 5.2 (t=2) and back on the table at 5.3.
  auto onTable = [&](double t) {
    AskOptions o;
    o.model = "JIDO";
    o.at = t;
    return values(e.ask(parseQuery("?o isOn TABLE"), o), "?o");
  };
  const auto at0 = onTable(0.0), between = onTable(1.0), at2 = onTable(2.0);
  CHECK(at0 == between);
  CHECK(std::find(at0.begin(), at0.end(), "PINK_BOX") != at0.end());
  CHECK(std::find(at2.begin(), at2.end(), "PINK_BOX") == at2.end());
  const auto periods = e.history("JIDO", {"PINK_BOX", "isOn", "TABLE"});
  REQUIRE(periods.size() >= 1);
  CHECK(periods.front().from == 0.0);
  CHECK(periods.front().to == 2.0);
}

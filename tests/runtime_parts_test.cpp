// The parts the engine is wired from, each on its own: subscriptions kept up to date from the
// changed facts (against a full match of the model after every update), binding (the same
// checks for a deployment and for the test harness), admission (all of an update or none).
#include <catch2/catch.hpp>

#include <random>
#include <set>

#include "binding/binding.hpp"
#include "knowledge/knowledge_base.hpp"
#include "knowledge/subscriptions.hpp"
#include "loading/plugin_loader.hpp"
#include "vantage/error.hpp"
#include "vantage/sdk/plugin.hpp"
#include "vantage/sdk/testing/harness.hpp"
#include "world/admission.hpp"
#include "world/scene.hpp"

using namespace vantage;

namespace {

// Random statements over a few entities and predicates, in the agents' models and the shared
// one, with the built-in rules deriving more (contains from isIn, focusesOn).
struct RandomStatements {
  std::mt19937 rng{20261222};
  std::vector<std::string> entities{"A", "B", "C", "D"};
  std::vector<std::string> predicates{"isIn", "isOn", "looksAt", "pointsAt"};
  std::vector<std::string> models{"", "ALICE", "BOB"};
  std::set<std::tuple<std::string, std::string, std::string, std::string>> stated;

  std::vector<core::BaseChange> next() {
    std::vector<core::BaseChange> out;
    const int n = 1 + static_cast<int>(rng() % 4);
    for (int i = 0; i < n; ++i) {
      const auto pick = [&](const std::vector<std::string>& v) { return v[rng() % v.size()]; };
      std::string s = pick(entities), p = pick(predicates), o = pick(entities), m = pick(models);
      if (p == "looksAt" || p == "pointsAt") s = m.empty() ? "ALICE" : m;
      const auto key = std::make_tuple(m, s, p, o);
      const bool had = stated.count(key) != 0;
      if (had) stated.erase(key);
      else stated.insert(key);
      out.push_back({had ? core::BaseChange::Op::Remove : core::BaseChange::Op::Add, {s, p, o, m, {}}, "random"});
    }
    return out;
  }
};

std::set<std::pair<std::string, Bindings>> keys(const std::vector<QueryAnswer>& answers) {
  std::set<std::pair<std::string, Bindings>> out;
  for (const auto& a : answers) out.emplace(a.model, a.bindings);
  return out;
}

}  // namespace

TEST_CASE("subscriptions: answers kept from the changed facts are those of a full match after every update", "[subscriptions]") {
  core::KnowledgeBase kb(builtinRules());
  core::Subscriptions subscriptions(kb);
  const std::vector<std::pair<std::string, std::string>> queries{
      {"?x isIn ?y", ""},                          // one pattern, every model
      {"?x isOn ?y, ?y isIn ?z", ""},              // a join
      {"?self looksAt ?o, ?o isIn ?c", "ALICE"},   // ?self, one model
      {"?c contains ?x, ?x ?p B", ""},             // an inferred fact and a variable predicate
      {"A isIn B", "BOB"},                         // no variable: holds or not
      {"?x isIn ?x", ""},                          // one variable twice
  };
  std::vector<std::set<std::pair<std::string, Bindings>>> held(queries.size());
  std::vector<int> announced(queries.size(), 0);
  for (std::size_t q = 0; q < queries.size(); ++q)
    subscriptions.onQuery(parseQuery(queries[q].first), queries[q].second, [&, q](const AnswerChange& c) {
      ++announced[q];
      const auto key = std::make_pair(c.answer.model, c.answer.bindings);
      if (c.op == FactChange::Op::Add) CHECK(held[q].insert(key).second);  // never announced twice
      else CHECK(held[q].erase(key) == 1);                                 // never a removal of what was not held
      CHECK(c.answer.facts.size() == parseQuery(queries[q].first).size());
    });
  RandomStatements statements;
  const std::vector<std::string> agents{"ALICE", "BOB"};
  for (int update = 1; update <= 300; ++update) {
    FactUpdate u;
    u.number = static_cast<std::uint64_t>(update);
    u.time = update;
    u.changes = kb.apply(statements.next(), agents, update);
    subscriptions.deliver(u);
    for (std::size_t q = 0; q < queries.size(); ++q) {
      std::vector<QueryAnswer> full;
      for (const auto& m : kb.models())
        if (queries[q].second.empty() || queries[q].second == m) {
          auto answers = matchQuery(parseQuery(queries[q].first), m, kb.facts(m));
          full.insert(full.end(), answers.begin(), answers.end());
        }
      INFO("update " << update << ", query '" << queries[q].first << "'");
      REQUIRE(held[q] == keys(full));
    }
  }
  for (std::size_t q = 0; q < queries.size(); ++q) {
    INFO("query '" << queries[q].first << "'");
    CHECK(announced[q] > 0);  // every query saw answers come and go
  }
}

TEST_CASE("subscriptions: a fact removed and added again in one update announces nothing", "[subscriptions]") {
  core::KnowledgeBase kb({});
  core::Subscriptions subscriptions(kb);
  FactUpdate u;
  u.changes = kb.apply({{core::BaseChange::Op::Add, {"A", "isOn", "T", "", {}}, "isOn"}}, {"ALICE"}, 1);
  subscriptions.deliver(u);
  int heard = 0;
  subscriptions.onQuery(parseQuery("?x isOn T"), "", [&](const AnswerChange&) { ++heard; });
  FactRecord f;
  f.model = "ALICE";
  f.subject = "A";
  f.predicate = "isOn";
  f.object = "T";
  u.changes = {{FactChange::Op::Remove, f, 2}, {FactChange::Op::Add, f, 2}};
  subscriptions.deliver(u);
  CHECK(heard == 0);
  u.changes = {{FactChange::Op::Remove, f, 3}};
  subscriptions.deliver(u);
  CHECK(heard == 1);
}

namespace {
// A relation whose promise of where it holds is broken (a locality margin that is not a number).
class BrokenLocality : public sdk::Relation {
 public:
  static sdk::RelationDescriptor descriptor() {
    sdk::RelationDescriptor d;
    d.name = "brokenLocality";
    d.version = "1.0.0";
    d.summary = "a locality that is not a number";
    d.predicates = {"isBroken"};
    d.dependencies = sdk::poseAndShapeOfBoth();
    d.cost = sdk::CostClass::Cheap;
    d.parameters = {sdk::ParameterSpec("margin", sdk::ParameterType::Number, 0.1, "a margin", "m", 0.0, 1.0)};
    return d;
  }
  void configure(const sdk::Parameters& p) override { margin_ = p.number("margin"); }
  std::optional<sdk::Locality> locality() const override { return sdk::Locality{margin_ > 0.5 ? std::nan("") : margin_, 0.0}; }
  void evaluate(const sdk::EvaluationContext&, const sdk::EntityId&, const sdk::EntityId&, sdk::FactSink&) const override {}

 private:
  double margin_ = 0.1;
};
}  // namespace

TEST_CASE("binding: the deployment and the test harness refuse the same configuration", "[binding]") {
  core::PluginLoader loader;
  loader.addStatic(BrokenLocality::descriptor(), [] { return std::make_unique<BrokenLocality>(); });
  Deployment d;
  d.file = "deployment.yaml";
  RelationSetting setting;
  setting.where = {"deployment.yaml", 7};
  setting.parameters["margin"] = ParameterSetting{"0.8", {"deployment.yaml", 8}};
  d.relations["brokenLocality"] = setting;
  // What bind() refuses, as "line: message"; "" when it binds.
  auto refusal = [&] {
    try {
      core::bind(d, loader, false);
      return std::string();
    } catch (const InputError& e) {
      return std::to_string(e.line()) + ": " + e.what();
    }
  };
  auto harness = [](double margin) {
    return sdk::testing::HarnessBase(BrokenLocality::descriptor(), std::make_unique<BrokenLocality>(), {},
                                     {{"margin", margin}}, 1);
  };
  CHECK_THAT(refusal(), Catch::StartsWith("7: ") && Catch::Contains("rejected its configuration: its locality() is not finite"));
  CHECK_THROWS_WITH(harness(0.8), Catch::Contains("its locality() is not finite"));
  // Out of range: the file's line in a deployment, the parameter's name in the harness.
  d.relations["brokenLocality"].parameters["margin"] = ParameterSetting{"2", {"deployment.yaml", 8}};
  CHECK_THAT(refusal(), Catch::StartsWith("8: ") && Catch::Contains("relations.brokenLocality.margin: 2 is outside [0, 1]"));
  CHECK_THROWS_WITH(core::parameterValues(BrokenLocality::descriptor(), {{"margin", 2.0}}), Catch::Contains("margin: 2"));
  CHECK_THROWS_WITH(core::parameterValues(BrokenLocality::descriptor(), {{"width", 1.0}}),
                    Catch::Contains("has no parameter 'width'"));
  // Within its promise, both bind it with the value set.
  d.relations["brokenLocality"].parameters["margin"] = ParameterSetting{"0.25", {"deployment.yaml", 8}};
  CHECK(refusal().empty());
  CHECK_NOTHROW(harness(0.25));
  const core::Binding binding = core::bind(d, loader, false);
  REQUIRE(binding.relations.size() == 1);
  CHECK(binding.relations[0].info.parameters.at("margin") == 0.25);
  CHECK(binding.relations[0].slot.relation->locality()->margin == 0.25);
}

TEST_CASE("admission: an update is applied whole or not at all, its error naming the field", "[admission]") {
  core::Scene scene;
  PerceptionUpdate first;
  ObjectSpec table;
  table.id = "TABLE";
  table.shape = sdk::BoxShape{{1, 1, 0.05}};
  first.add_objects.push_back({table, ""});
  core::admit(scene, first, {}).applyTo(scene);
  REQUIRE(scene.contains("TABLE"));

  PerceptionUpdate second;  // a valid addition and move, then a move of what does not exist
  ObjectSpec cup = table;
  cup.id = "CUP";
  second.add_objects.push_back({cup, ""});
  second.moves.push_back({{"TABLE", Pose::Identity()}, ""});
  second.moves.push_back({{"GHOST", Pose::Identity()}, "update.move[1]"});
  try {
    core::admit(scene, second, {});
    FAIL("admitted");
  } catch (const UpdateError& e) {
    CHECK(e.field() == "update.move[1]");
    CHECK_THAT(e.what(), Catch::Contains("no entity 'GHOST'"));
  }
  CHECK_FALSE(scene.contains("CUP"));
  // What an update removes is gone for the items after it; what it adds is there.
  PerceptionUpdate third;
  third.remove.push_back({"TABLE", ""});
  third.moves.push_back({{"TABLE", Pose::Identity()}, ""});
  CHECK_THROWS_WITH(core::admit(scene, third, {}), Catch::Contains("no entity 'TABLE'"));
  PerceptionUpdate fourth;
  fourth.add_objects.push_back({cup, ""});
  fourth.moves.push_back({{"CUP", Pose(Eigen::Translation3d(0, 0, 1))}, ""});
  std::vector<EntityId> removed;
  core::admit(scene, fourth, {}).applyTo(scene, [&](const EntityId& id) { removed.push_back(id); });
  CHECK(scene.pose("CUP").translation().z() == 1);
  CHECK(removed.empty());
}

TEST_CASE("admission: the test harness refuses the perception an engine refuses, in the same words", "[admission][binding]") {
  sdk::testing::HarnessBase h(BrokenLocality::descriptor(), std::make_unique<BrokenLocality>(), {}, {{"margin", 0.1}}, 1);
  Engine engine;
  // What each refuses, as its message (without the field, which each names its own way).
  auto refused = [](auto&& call) {
    try {
      call();
      return std::string();
    } catch (const UsageError& e) {
      return e.message();
    }
  };
  sdk::testing::EntitySpec giant;
  giant.id = "GIANT";
  giant.kind = EntityKind::Human;
  giant.agent.height = 10;
  AgentSpec giant_spec;
  giant_spec.id = "GIANT";
  giant_spec.state.height = 10;
  const std::string words = refused([&] { engine.addAgent(giant_spec); });
  CHECK(words == "a human's height is from 0.5 to 2.5 m, not 10");
  CHECK(refused([&] { h.add(giant); }) == words);
  CHECK(refused([&] { h.move("GHOST", Pose::Identity()); }) == refused([&] { engine.move("GHOST", Pose::Identity()); }));
  CHECK(refused([&] { h.remove("GHOST"); }) == "no entity 'GHOST' in the scene");
  CHECK(refused([&] { h.gaze("GHOST", Vec3(1, 0, 1)); }) == refused([&] { engine.setGaze("GHOST", Vec3(1, 0, 1)); }));
  // Accepted, it is in the harness's scene.
  giant.agent.height = 1.9;
  h.add(giant);
  CHECK(h.scene().contains("GIANT"));
  CHECK(refused([&] { h.add(giant); }) == "'GIANT' is already in the scene");
}

// The change-triggered scheduler, seen through the embedding API with relations linked in.
#include <catch2/catch.hpp>
#include <vantage/diagnostics.hpp>

#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "test_support.hpp"
#include "vantage/error.hpp"

using namespace vantage;
using namespace vantage::testing;

namespace {
// States `O isSeenBy A` for every (object, agent) pair; declares the object's pose and the
// agent's gaze as dependencies.
class Watch final : public sdk::Relation {
 public:
  static sdk::RelationDescriptor describe() {
    sdk::RelationDescriptor d;
    d.name = "watch";
    d.version = "1.0.0";
    d.object = sdk::ArgumentKind::Agent;
    d.dependencies = {{sdk::Role::Subject, sdk::Aspect::Pose}, {sdk::Role::Object, sdk::Aspect::Gaze}};
    d.predicates = {"isSeenBy"};
    return d;
  }
  void evaluate(const sdk::EvaluationContext& c, const sdk::EntityId& o, const sdk::EntityId& a,
                sdk::FactSink& out) const override {
    const double x = c.scene.pose(o).translation().x();
    if (x < 1.0) out.state({o, "isSeenBy", a, a, {{"x", x}}});
  }
};

std::vector<std::pair<sdk::RelationDescriptor, sdk::RelationFactory>> linked() {
  return {{Watch::describe(), [] { return std::unique_ptr<sdk::Relation>(std::make_unique<Watch>()); }}};
}

EngineOptions onlyWatch() {
  EngineOptions o;
  o.search_plugins = false;
  o.linked_relations = linked();
  return o;
}

void scene(Engine& e, int objects) {
  e.addAgent(human("ACHILE", {0, 0, 0}));
  e.addAgent(robot("JIDO", {2, 0, 0}, 180));
  for (int i = 0; i < objects; ++i) e.addObject(box("O" + std::to_string(i), {0.1, 0.1, 0.1}, {0.1 * i, 0, 0.8}));
}
}  // namespace

TEST_CASE("only the pairs whose declared dependencies changed are re-evaluated", "[scheduler]") {
  Engine e({}, onlyWatch());
  scene(e, 5);
  e.step(0);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 10);  // 5 objects x 2 agents
  e.move("O3", sdk::testing::poseAt({0.5, 0.5, 0.8}));
  e.step(1);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 2);   // O3 with each agent
  e.setGaze("ACHILE", Vec3{1, 0, 1});
  e.step(2);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 5);   // every object with ACHILE
  e.move("ACHILE", sdk::testing::poseAt({0, 1, 0}));  // the agent's pose is not a dependency
  e.step(3);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 0);
  e.step(4);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 0);   // nothing changed
}

TEST_CASE("adding and removing entities evaluates the new pairs and withdraws the old facts", "[scheduler]") {
  Engine e({}, onlyWatch());
  scene(e, 2);
  e.step(0);
  e.addObject(box("NEW", {0.1, 0.1, 0.1}, {0.5, 0, 0.8}));
  auto changes = e.step(1);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 2);
  CHECK(changed(changes, FactChange::Op::Add, "ACHILE", "NEW", "isSeenBy", "ACHILE"));
  e.remove("NEW");
  changes = e.step(2);
  CHECK(changed(changes, FactChange::Op::Remove, "ACHILE", "NEW", "isSeenBy", "ACHILE"));
  CHECK(changed(changes, FactChange::Op::Remove, "JIDO", "NEW", "isSeenBy", "JIDO"));
  e.remove("JIDO");
  changes = e.step(3);
  CHECK(changed(changes, FactChange::Op::Remove, "JIDO", "O0", "isSeenBy", "JIDO"));
  CHECK(e.models() == std::vector<std::string>{"ACHILE"});
}

TEST_CASE("a change of measurement alone prints nothing - a fact that stops holding is removed", "[scheduler]") {
  Engine e({}, onlyWatch());
  scene(e, 1);
  e.step(0);
  e.move("O0", sdk::testing::poseAt({0.5, 0, 0.8}));
  CHECK(e.step(1).empty());
  for (const auto& f : e.facts("ACHILE"))
    if (f.subject == "O0") CHECK(std::get<double>(f.measurement.at(0).second) == Approx(0.5));
  e.move("O0", sdk::testing::poseAt({1.5, 0, 0.8}));
  const auto changes = e.step(2);
  CHECK(changes.size() == 2);
  CHECK(changed(changes, FactChange::Op::Remove, "ACHILE", "O0", "isSeenBy", "ACHILE"));
}

TEST_CASE("on_demand: facts appear only through a query, and are the same facts", "[scheduler]") {
  Deployment d;
  d.relations["watch"] = RelationSetting{"watch", {}, std::nullopt, sdk::Trigger::OnDemand, std::nullopt, {}, std::nullopt, std::nullopt};
  Engine lazy(d, onlyWatch());
  Engine eager({}, onlyWatch());
  scene(lazy, 3);
  scene(eager, 3);
  CHECK(lazy.step(0).empty());
  CHECK(vantage::Diagnostics(lazy).lastStepEvaluations().at("watch") == 0);
  eager.step(0);
  const auto answer = lazy.query("watch", "ACHILE", "O1", 0.5);
  CHECK(changed(answer, FactChange::Op::Add, "ACHILE", "O1", "isSeenBy", "ACHILE"));
  CHECK(hasFact(lazy.facts("ACHILE"), "O1", "isSeenBy", "ACHILE"));
  CHECK(hasFact(eager.facts("ACHILE"), "O1", "isSeenBy", "ACHILE"));
  CHECK_FALSE(hasFact(lazy.facts("ACHILE"), "O2", "isSeenBy", "ACHILE"));  // not asked
  CHECK_THROWS_AS(lazy.query("nothing", "ACHILE", "O1", 1), std::invalid_argument);
  CHECK_THROWS_AS(lazy.query("watch", "O1", "O2", 1), std::invalid_argument);  // O1 is not an agent
}

TEST_CASE("periodic: every pair once per period of scene time", "[scheduler]") {
  Deployment d;
  d.relations["watch"] = RelationSetting{"watch", {}, std::nullopt, sdk::Trigger::Periodic, 1.0, {}, std::nullopt, std::nullopt};
  Engine e(d, onlyWatch());
  scene(e, 2);
  e.step(0.0);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 4);
  e.step(0.5);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 0);
  e.step(1.0);
  CHECK(vantage::Diagnostics(e).lastStepEvaluations().at("watch") == 4);
}

TEST_CASE("subscribers see every change in order, until they unsubscribe", "[scheduler]") {
  Engine e({}, onlyWatch());
  std::vector<FactChange> seen;
  const int id = e.subscribe([&](const FactChange& c) { seen.push_back(c); });
  scene(e, 2);
  const auto changes = e.step(0);
  CHECK(seen.size() == changes.size());
  CHECK(seen.size() == 4);
  e.unsubscribe(id);
  e.move("O0", sdk::testing::poseAt({3, 0, 0}));
  CHECK(e.step(1).size() == 2);
  CHECK(seen.size() == 4);
}

TEST_CASE("bad perception input is refused and the scene stays as it was", "[scheduler]") {
  Engine e({}, onlyWatch());
  scene(e, 1);
  e.step(0);
  Pose nan = Pose::Identity();
  nan.translation().x() = std::nan("");
  CHECK_THROWS_WITH(e.move("O0", nan), Catch::Contains("not finite"));
  CHECK_THROWS_WITH(e.move("GHOST", Pose::Identity()), Catch::Contains("no entity 'GHOST'"));
  CHECK_THROWS_WITH(e.addObject(box("O0", {1, 1, 1}, {0, 0, 0})), Catch::Contains("already in the scene"));
  CHECK_THROWS_WITH(e.addObject(box("bad id", {1, 1, 1}, {0, 0, 0})), Catch::Contains("not an id"));
  CHECK_THROWS_WITH(e.setGaze("O0", Vec3{0, 0, 0}), Catch::Contains("no agent 'O0'"));
  ObjectSpec mug{"MUG", sdk::MeshShape{"/nonexistent/mug.obj", 1.0, {}, {}}, Pose::Identity(), true};
  CHECK_THROWS_WITH(e.addObject(mug), Catch::Contains("/nonexistent/mug.obj") && Catch::Contains("not found"));
  CHECK(e.step(1).empty());
  CHECK(hasFact(e.facts("ACHILE"), "O0", "isSeenBy", "ACHILE"));
}

namespace {
// A concurrent relation that takes a while per pair, notes which thread ran it, and fails for
// one object.
std::mutex threads_mutex;
std::set<std::thread::id> threads_seen;
class SlowWatch final : public sdk::Relation {
 public:
  static sdk::RelationDescriptor describe() {
    sdk::RelationDescriptor d = Watch::describe();
    d.name = "slowWatch";
    d.concurrent = true;
    return d;
  }
  void evaluate(const sdk::EvaluationContext& c, const sdk::EntityId& o, const sdk::EntityId& a,
                sdk::FactSink& out) const override {
    {
      std::lock_guard lock(threads_mutex);
      threads_seen.insert(std::this_thread::get_id());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (o == "O3") throw std::runtime_error("no view of O3");
    out.state({o, "isSeenBy", a, a, {{"x", c.scene.pose(o).translation().x()}}});
  }
};
}  // namespace

TEST_CASE("a concurrent relation's pairs run on several threads, with each failure kept for its pair", "[scheduler][threads]") {
  EngineOptions o;
  o.search_plugins = false;
  o.threads = 3;
  o.linked_relations = {{SlowWatch::describe(), [] { return std::unique_ptr<sdk::Relation>(std::make_unique<SlowWatch>()); }}};
  Engine engine({}, o);
  scene(engine, 12);
  threads_seen.clear();
  engine.step(0);
  CHECK(threads_seen.size() > 1);
  // Every pair but O3's stated its fact, in the agent's model, with its own measurement.
  for (int i = 0; i < 12; ++i)
    for (const std::string agent : {"ACHILE", "JIDO"}) {
      const std::string id = "O" + std::to_string(i);
      INFO(id << " " << agent);
      CHECK(hasFact(engine.facts(agent), id, "isSeenBy", agent) == (i != 3));
    }
  REQUIRE(engine.failures().size() == 2);
  for (const auto& f : engine.failures()) {
    CHECK(f.relation == "slowWatch");
    CHECK(f.subject == "O3");
    CHECK(f.message.find("no view of O3") != std::string::npos);
  }
}

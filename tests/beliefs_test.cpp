// Per-agent beliefs: each agent's model holds what that agent could know.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
using vantage::testing::box;
using vantage::testing::changed;
using vantage::testing::hasFact;
using vantage::testing::human;
using vantage::testing::realPlugins;
using vantage::testing::robot;
using Op = FactChange::Op;

namespace {

bool holds(const Engine& e, const std::string& model, const std::string& s, const std::string& p, const std::string& o) {
  return hasFact(e.facts(model), s, p, o);
}

// What @p model holds about @p subject with @p predicate, besides isVisible.
std::vector<std::string> objectsOf(const Engine& e, const std::string& model, const std::string& subject,
                                   const std::string& predicate) {
  std::vector<std::string> out;
  for (const auto& f : e.facts(model))
    if (f.subject == subject && f.predicate == predicate) out.push_back(f.object);
  return out;
}

Deployment shared() {
  Deployment d;
  d.beliefs = BeliefSetting{};
  d.beliefs->mode = BeliefSetting::Mode::Shared;
  return d;
}

void tableScene(Engine& e) { vantage::testing::tableWithScreen(e); }

}  // namespace

TEST_CASE("beliefs: the Sally-Anne test", "[beliefs][e2e]") {
  const Scenario scenario = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/sally_anne.yaml");
  ScenarioReplay replay(scenario, realPlugins());
  Engine& e = replay.engine();
  REQUIRE(e.perAgentBeliefs());
  auto run = [&](const std::string& label) {
    for (std::size_t i = 0; i < replay.steps().size(); ++i)
      if (replay.steps()[i].label == label) return replay.run(i);
    FAIL("no step " << label);
    return StepOutcome{};
  };

  run("start");
  for (const auto* model : {"SALLY", "ANNE", "JIDO"}) {
    INFO(model);
    CHECK(holds(e, model, "MARBLE", "isIn", "BASKET"));
    CHECK(holds(e, model, "BASKET", "contains", "MARBLE"));  // rules run on each model's facts
  }
  run("sally_leaves");
  run("anne_takes");
  CHECK(holds(e, "SALLY", "MARBLE", "isIn", "BASKET"));  // she did not see it go
  CHECK_FALSE(holds(e, "ANNE", "MARBLE", "isIn", "BASKET"));
  run("anne_hides");
  run("sally_returns");
  // The false belief: Sally's model keeps what she saw; Anne's and the robot's have the box.
  CHECK(objectsOf(e, "SALLY", "MARBLE", "isIn") == std::vector<std::string>{"BASKET"});
  CHECK(holds(e, "SALLY", "BASKET", "contains", "MARBLE"));
  for (const auto* model : {"ANNE", "JIDO"}) {
    INFO(model);
    CHECK(objectsOf(e, model, "MARBLE", "isIn") == std::vector<std::string>{"BOX"});
    CHECK(holds(e, model, "BOX", "contains", "MARBLE"));
  }
  // Relative to Sally, where she believes it is: in front of her, near.
  CHECK(holds(e, "SALLY", "MARBLE", "isNear", "SALLY"));
  CHECK(holds(e, "SALLY", "MARBLE", "isLocatedAt", "front"));
  // What she can do now is computed on the scene: she does not see the marble in the box.
  CHECK(holds(e, "SALLY", "MARBLE", "isVisible", "false"));
  // Each belief fact says when she perceived what it rests on.
  for (const auto& f : e.facts("SALLY"))
    if (f.subject == "MARBLE" && f.predicate == "isIn") {
      const auto at = std::find_if(f.measurement.begin(), f.measurement.end(),
                                   [](const auto& kv) { return kv.first == "subject_perceived_at"; });
      REQUIRE(at != f.measurement.end());
      CHECK(std::get<double>(at->second) == 0.0);
    }
  // The divergence, as the robot would say it.
  const auto d = e.divergences("SALLY");
  const auto in = std::find_if(d.begin(), d.end(), [](const Divergence& x) { return x.predicate == "isIn"; });
  REQUIRE(in != d.end());
  CHECK(in->subject == "MARBLE");
  CHECK(in->believed == std::vector<std::string>{"BASKET"});
  CHECK(in->actual == std::vector<std::string>{"BOX"});
  CHECK(in->text() == "SALLY believes MARBLE isIn BASKET; it isIn BOX (SALLY last perceived MARBLE at t=0)");
  CHECK(e.divergences("ANNE").empty());
  CHECK(e.divergences("JIDO").empty());

  // She looks into the open basket: two updates with the place empty are not enough...
  run("sally_looks");
  run("sally_looks_again");
  CHECK(holds(e, "SALLY", "MARBLE", "isIn", "BASKET"));
  // ... the third (gone_after: 3) takes her belief of the marble's place.
  const auto gone = run("sally_sees_it_gone");
  CHECK(changed(gone.changes, Op::Remove, "SALLY", "MARBLE", "isIn", "BASKET"));
  CHECK(changed(gone.changes, Op::Remove, "SALLY", "BASKET", "contains", "MARBLE"));
  CHECK(objectsOf(e, "SALLY", "MARBLE", "isIn").empty());
  CHECK(objectsOf(e, "SALLY", "MARBLE", "isLocatedAt").empty());
  const auto lost = e.divergences("SALLY");
  REQUIRE_FALSE(lost.empty());
  CHECK_FALSE(lost.front().subject_located);
  CHECK(std::any_of(lost.begin(), lost.end(), [](const Divergence& x) {
    return x.text() == "SALLY does not know where MARBLE is; it isIn BOX (SALLY last perceived MARBLE at t=0)";
  }));

  // Told, she knows.
  const auto told = run("anne_tells");
  CHECK(changed(told.changes, Op::Add, "SALLY", "MARBLE", "isIn", "BOX"));
  CHECK(holds(e, "SALLY", "BOX", "contains", "MARBLE"));
  CHECK(e.divergences("SALLY").empty());
  CHECK(e.incrementalDiscrepancies().empty());
  CHECK(e.failures().empty());
}

TEST_CASE("beliefs: gone_after counts the updates with the believed place seen empty", "[beliefs]") {
  Scenario scenario = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/sally_anne.yaml");
  scenario.deployment.beliefs->gone_after = 1;
  ScenarioReplay replay(scenario, realPlugins());
  Engine& e = replay.engine();
  for (std::size_t i = 0; i < replay.steps().size(); ++i) {
    const auto out = replay.run(i);
    if (replay.steps()[i].label == "sally_returns") CHECK(holds(e, "SALLY", "MARBLE", "isIn", "BASKET"));
    if (replay.steps()[i].label == "sally_looks") {
      CHECK(changed(out.changes, Op::Remove, "SALLY", "MARBLE", "isIn", "BASKET"));
      break;
    }
  }
}

TEST_CASE("beliefs: an object moved while occluded from one agent only", "[beliefs]") {
  Engine e({}, realPlugins());
  tableScene(e);
  e.step(0);
  for (const auto* model : {"BOB", "CAROL", "JIDO"}) {
    INFO(model);
    CHECK(holds(e, model, "CUP", "isOn", "TABLE"));
  }
  // The cup onto the book, behind the screen from Carol's side; Bob sees it go.
  e.move("CUP", sdk::testing::poseAt({0, 0.7, 0.84}));
  e.step(1);
  CHECK(holds(e, "BOB", "CUP", "isOn", "BOOK"));
  CHECK(holds(e, "JIDO", "CUP", "isOn", "BOOK"));
  CHECK(holds(e, "CAROL", "CUP", "isOn", "TABLE"));
  CHECK_FALSE(holds(e, "CAROL", "CUP", "isOn", "BOOK"));
  CHECK(holds(e, "CAROL", "CUP", "isVisible", "false"));
  const auto d = e.divergences("CAROL");
  REQUIRE(d.size() >= 1);
  CHECK(std::any_of(d.begin(), d.end(), [](const Divergence& x) {
    return x.subject == "CUP" && x.predicate == "isOn" && x.believed == std::vector<std::string>{"TABLE"} &&
           x.actual == std::vector<std::string>{"BOOK"};
  }));
  CHECK(e.divergences("BOB").empty());
  CHECK(e.incrementalDiscrepancies().empty());

  // With shared beliefs every model is computed on the scene, as before.
  Engine s(shared(), realPlugins());
  tableScene(s);
  s.step(0);
  s.move("CUP", sdk::testing::poseAt({0, 0.7, 0.84}));
  s.step(1);
  CHECK_FALSE(s.perAgentBeliefs());
  CHECK(holds(s, "CAROL", "CUP", "isOn", "BOOK"));
  CHECK(s.divergences("CAROL").empty());
}

TEST_CASE("beliefs: two people who each saw a different half of a sequence", "[beliefs]") {
  Engine e({}, realPlugins());
  tableScene(e);
  e.remove("SCREEN");
  e.step(0);
  // Carol turns away; the cup goes onto the book; Bob sees it.
  e.move("CAROL", sdk::testing::poseAt({0, 1.5, 0}, {0, 0, 90}));
  e.step(1);
  e.move("CUP", sdk::testing::poseAt({0, 0.7, 0.84}));
  e.step(2);
  // Bob turns away, Carol turns back; the cup goes onto the plate; Carol sees it.
  e.move("BOB", sdk::testing::poseAt({0, -1.5, 0}, {0, 0, -90}));
  e.move("CAROL", sdk::testing::poseAt({0, 1.5, 0}, {0, 0, -90}));
  e.step(3);
  CHECK(holds(e, "CAROL", "CUP", "isOn", "BOOK"));  // she saw it there on turning back
  e.move("CUP", sdk::testing::poseAt({0, -0.6, 0.82}));
  e.step(4);
  CHECK(holds(e, "BOB", "CUP", "isOn", "BOOK"));
  CHECK_FALSE(holds(e, "BOB", "CUP", "isOn", "PLATE"));
  CHECK(holds(e, "CAROL", "CUP", "isOn", "PLATE"));
  CHECK(holds(e, "JIDO", "CUP", "isOn", "PLATE"));
  CHECK(e.divergences("CAROL").empty());
  CHECK_FALSE(e.divergences("BOB").empty());
  CHECK(e.incrementalDiscrepancies().empty());
}

TEST_CASE("beliefs: an agent leaving and re-entering keeps what it believed", "[beliefs]") {
  Engine e({}, realPlugins());
  tableScene(e);
  e.remove("SCREEN");
  e.step(0);
  REQUIRE(holds(e, "CAROL", "CUP", "isOn", "TABLE"));
  // Carol leaves the room: no model while she is away.
  e.remove("CAROL");
  e.step(1);
  const auto models = e.models();
  CHECK(std::find(models.begin(), models.end(), "CAROL") == models.end());
  e.move("CUP", sdk::testing::poseAt({0, -0.6, 0.82}));  // onto the plate
  e.step(2);
  // She comes back facing the door: her model is what she believed when she left.
  e.addAgent(human("CAROL", {0, 1.5, 0}, 90));
  e.step(3);
  CHECK(holds(e, "CAROL", "CUP", "isOn", "TABLE"));
  CHECK_FALSE(holds(e, "CAROL", "CUP", "isOn", "PLATE"));
  CHECK(holds(e, "BOB", "CUP", "isOn", "PLATE"));
  // She turns round and sees it.
  e.move("CAROL", sdk::testing::poseAt({0, 1.5, 0}, {0, 0, -90}));
  e.step(4);
  CHECK(holds(e, "CAROL", "CUP", "isOn", "PLATE"));
  CHECK(e.incrementalDiscrepancies().empty());
}

TEST_CASE("beliefs: what an agent never perceived is not in its model, until it is told", "[beliefs]") {
  Engine e({}, realPlugins());
  tableScene(e);
  e.remove("SCREEN");
  e.move("CAROL", sdk::testing::poseAt({0, 1.5, 0}, {0, 0, 90}));  // facing away from the start
  e.step(0);
  for (const auto& f : e.facts("CAROL"))
    for (const auto* object : {"CUP", "BOOK", "PLATE"})
      CHECK((f.predicate == "isVisible" || (f.subject != object && f.object != object)));
  CHECK(holds(e, "CAROL", "TABLE", "isLocatedAt", "back"));  // furniture: known where it is
  CHECK(holds(e, "CAROL", "CUP", "isVisible", "false"));  // what she can do now: on the scene
  CHECK(holds(e, "JIDO", "CUP", "isOn", "TABLE"));
  const auto d = e.divergences("CAROL");
  CHECK(std::any_of(d.begin(), d.end(), [](const Divergence& x) {
    return x.text() == "CAROL has not perceived CUP; it isOn TABLE";
  }));
  e.inform("CAROL", "CUP");
  CHECK_FALSE(holds(e, "CAROL", "CUP", "isOn", "TABLE"));  // applied at the next step
  const auto told = e.step(1);
  CHECK(changed(told, Op::Add, "CAROL", "CUP", "isOn", "TABLE"));  // furniture is known to all
  CHECK(holds(e, "CAROL", "CUP", "isLocatedAt", "back"));
  CHECK_FALSE(holds(e, "CAROL", "BOOK", "isOn", "TABLE"));  // told of the cup alone
  // Telling names an agent and an object of the scene.
  CHECK_THROWS_AS(e.inform("NOBODY", "CUP"), UsageError);
  CHECK_THROWS_AS(e.inform("CAROL", "NOTHING"), UsageError);
  CHECK_THROWS_AS(e.inform("CAROL", "BOB"), UsageError);
  CHECK_THROWS_AS(e.divergences("CUP"), UsageError);
}

TEST_CASE("beliefs: an object reshaped unseen keeps its old shape in the belief", "[beliefs]") {
  Engine e({}, realPlugins());
  tableScene(e);
  e.remove("SCREEN");
  sdk::MeshShape bowl;
  bowl.path = std::string(VANTAGE_EXAMPLES_DIR) + "/meshes/bowl.obj";  // open, 0.18 m across
  bowl.scale = 2.0;
  e.addObject({"CRATE", bowl, sdk::testing::poseAt({0.3, 0.5, 0.82}), true});
  e.addObject(box("TOY", {0.05, 0.05, 0.05}, {0.3, 0.5, 0.78}));
  e.step(0);
  REQUIRE(holds(e, "CAROL", "TOY", "isIn", "CRATE"));
  e.move("CAROL", sdk::testing::poseAt({0, 1.5, 0}, {0, 0, 90}));  // turns away
  e.step(1);
  // The crate is swapped for a flat tray of the same name: the toy is no longer in it.
  PerceptionUpdate swap;
  swap.remove.push_back({"CRATE", "remove"});
  swap.add_objects.push_back({box("CRATE", {0.36, 0.36, 0.02}, {0.3, 0.5, 0.76}), "add"});
  e.apply(swap);
  e.step(2);
  CHECK_FALSE(holds(e, "JIDO", "TOY", "isIn", "CRATE"));
  CHECK(holds(e, "CAROL", "TOY", "isIn", "CRATE"));  // the crate she saw
  CHECK(e.incrementalDiscrepancies().empty());
  e.move("CAROL", sdk::testing::poseAt({0, 1.5, 0}, {0, 0, -90}));  // turns back
  e.step(3);
  CHECK_FALSE(holds(e, "CAROL", "TOY", "isIn", "CRATE"));
}

TEST_CASE("beliefs: settings are checked, naming the file and line", "[beliefs][config]") {
  namespace fs = std::filesystem;
  const fs::path scratch = fs::temp_directory_path() / ("vantage_beliefs_" + std::to_string(::getpid()));
  fs::create_directories(scratch);
  const std::string dir = scratch.string();
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = dir + "/" + name;
    std::ofstream(path) << text;
    return path;
  };
  auto error = [&](const std::string& text) {
    try {
      loadDeployment(write("beliefs.yaml", text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK_THAT(error("beliefs: sometimes\n"), Catch::Contains("beliefs.yaml:1") && Catch::Contains("expected 'per_agent' or 'shared'"));
  CHECK_THAT(error("beliefs:\n  gone_after: 0\n"), Catch::Contains("beliefs.yaml:2") && Catch::Contains("beliefs.gone_after"));
  CHECK_THAT(error("beliefs:\n  seen_ratio: 1.5\n"), Catch::Contains("beliefs.seen_ratio"));
  CHECK_THAT(error("beliefs:\n  absence_seen_in: nose\n"), Catch::Contains("'attention' or 'field_of_view'"));
  CHECK_THAT(error("beliefs:\n  modes: shared\n"), Catch::Contains("unknown key 'modes'"));
  CHECK_THAT(error("beliefs:\n  furniture: maybe\n"), Catch::Contains("'known' or 'perceived'"));
  CHECK(loadDeployment(write("ok.yaml", "beliefs: shared\n")).beliefSettings().mode == BeliefSetting::Mode::Shared);

  // Per-agent beliefs written, and no perception relation to learn from: an error at its line.
  Deployment d = loadDeployment(write("no_sees.yaml", "relations:\n  sees: {enabled: false}\nbeliefs:\n  mode: per_agent\n"));
  try {
    Engine e(d, realPlugins());
    FAIL("accepted");
  } catch (const InputError& ex) {
    CHECK(ex.line() == 4);
    CHECK_THAT(ex.what(), Catch::Contains("relation 'sees' does not run"));
  }
  // Not written: every model on the scene, with a notice.
  Deployment quiet = loadDeployment(write("quiet.yaml", "relations:\n  sees: {enabled: false}\n"));
  Engine e(quiet, realPlugins());
  CHECK_FALSE(e.perAgentBeliefs());
  REQUIRE(e.notices().size() == 1);
  CHECK_THAT(e.notices()[0], Catch::Contains("beliefs: shared"));

  // A scenario's inform: ids checked at their line, and against the scene at that step.
  const std::string scene =
      "format: vantage-scenario/1\nagents:\n  - {id: SALLY, kind: human, pose: {xyz: [0, 0, 0]}}\n"
      "objects:\n  - {id: MARBLE, shape: {sphere: 0.02}, pose: {xyz: [1, 0, 0.8]}}\nsteps:\n  - at: 0\n";
  auto scenarioError = [&](const std::string& steps) {
    try {
      ScenarioReplay replay(loadScenario(write("inform.yaml", scene + steps)), realPlugins());
      replay.runAll();
    } catch (const InputError& ex) {
      return std::string(ex.what());
    }
    return std::string("accepted");
  };
  CHECK(scenarioError("  - at: 1\n    inform: {SALLY: [MARBLE]}\n") == "accepted");
  CHECK_THAT(scenarioError("  - at: 1\n    inform: {ANNE: [MARBLE]}\n"),
             Catch::Contains("inform.yaml:9") && Catch::Contains("'ANNE' is not an agent"));
  CHECK_THAT(scenarioError("  - at: 1\n    inform: {SALLY: [SALLY]}\n"), Catch::Contains("inform names objects"));
  CHECK_THAT(scenarioError("  - at: 1\n    remove: [MARBLE]\n  - at: 2\n    inform: {SALLY: [MARBLE]}\n"),
             Catch::Contains("inform.yaml:11: steps[2].inform.SALLY") && Catch::Contains("in the scene at this step"));
  fs::remove_all(scratch);
}

// Restarts restore the scene: the journal records the perception applied with each update
// (as scenario steps) and the beliefs each update changed; an engine restarted on it has
// the same entities, poses, agents, postures and beliefs, and from then on computes what an
// engine that never stopped computes. The reference is always an uninterrupted run.
#include <catch2/catch.hpp>

#include <filesystem>

#include "config/recording.hpp"
#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/journal.hpp"
#include "vantage/host/replay.hpp"

using namespace vantage;
namespace fs = std::filesystem;

namespace {
struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("vantage-restore") {}
};

// Every model's facts, as subject predicate object.
std::map<std::string, std::vector<std::string>> knowledge(const Engine& e) {
  std::map<std::string, std::vector<std::string>> out;
  for (const auto& m : e.models())
    for (const auto& f : e.facts(m)) out[m].push_back(f.subject + " " + f.predicate + " " + f.object);
  return out;
}

// A scenario step's perception, as a perception client sends it: one update, then its informs.
void admit(Engine& e, const ScenarioStep& s) {
  e.apply(s.perception);
  for (const auto& [agent, objects] : s.informs)
    for (const auto& o : objects) e.inform(agent, o);
}

EngineOptions journaled(const std::string& path) {
  EngineOptions o = testing::realPlugins();
  o.journal_path = path;
  o.resume = EngineOptions::Resume::Continue;
  return o;
}
}  // namespace

TEST_CASE("restore: a restart in the middle of Sally-Anne keeps Sally's false belief, and goes on as if never stopped",
          "[restore][journal][beliefs]") {
  const Scenario sc = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/sally_anne.yaml");
  // The uninterrupted run: every model's facts after each step.
  std::vector<std::map<std::string, std::vector<std::string>>> expected;
  {
    ScenarioReplay reference(sc, testing::realPlugins());
    for (std::size_t i = 0; i < reference.size(); ++i) {
      reference.run(i);
      expected.push_back(knowledge(reference.engine()));
    }
  }
  REQUIRE(expected.size() == 9);
  auto has = [](const std::vector<std::string>& facts, const std::string& f) {
    return std::find(facts.begin(), facts.end(), f) != facts.end();
  };
  // After Anne hid the marble, Sally (away) believes it in the basket.
  REQUIRE(has(expected[3].at("SALLY"), "MARBLE isIn BASKET"));
  REQUIRE(has(expected[3].at("JIDO"), "MARBLE isIn BOX"));

  for (std::size_t stop : {2u, 3u, 4u, 6u}) {
    DYNAMIC_SECTION("stopped after step " << stop + 1) {
      TempDir dir;
      const std::string journal = dir.file("sally.db");
      {
        ScenarioReplay first(sc, journaled(journal));
        for (std::size_t i = 0; i <= stop; ++i) first.run(i);
      }
      ScenarioReplay second(sc, journaled(journal));  // a new process: nothing perceived yet
      Engine& e = second.engine();
      REQUIRE(e.restoredScene());
      CHECK(e.restoredScene()->through == stop + 1);
      CHECK(e.restoredScene()->entities == 8);
      CHECK(e.restoredScene()->beliefs > 0);
      CHECK(e.entityCount() == 8);
      // Where each entity was at the last update, exactly.
      CHECK(e.poseOf("MARBLE")->translation().isApprox(stop >= 3 ? Vec3(0.6, 0.0, 0.777) : Vec3(0.1, -0.3, 1.1)));
      // The facts served before anything new is perceived are those of the restored scene.
      CHECK(knowledge(e) == expected[stop]);
      // The rest of the story, as perception reports it: the same facts as the run that never stopped.
      for (std::size_t i = stop + 1; i < sc.steps.size(); ++i) {
        admit(e, sc.steps[i]);
        e.setUpdateTag("step " + std::to_string(i + 1));
        e.step(sc.steps[i].at);
        INFO("step " << i + 1 << " " << sc.steps[i].label);
        CHECK(knowledge(e) == expected[i]);
      }
    }
  }
}

TEST_CASE("restore: the recording folds what came between two updates into one step with the same effect",
          "[restore][journal]") {
  TempDir dir;
  const std::string journal = dir.file("fold.db");
  auto box = [](const std::string& id, Vec3 at) { return testing::box(id, {0.1, 0.1, 0.1}, at); };
  {
    Engine e(Deployment{}, journaled(journal));
    e.addAgent(testing::human("ACHILE", {1.2, 0, 0}, 180));
    e.addObject(testing::box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
    e.addObject(box("A", {0, 0, 0.8}));
    e.addObject(box("B", {0.2, 0, 0.8}));
    e.step(0.0);
    // Between two updates: an object added then moved, one added then removed, one removed
    // and added again elsewhere, a gaze set twice, a posture.
    e.addObject(box("C", {0, 0.2, 0.8}));
    e.move("C", sdk::testing::poseAt({0, -0.2, 0.8}));
    e.addObject(box("GONE", {0, 0.3, 0.8}));
    e.remove("GONE");
    e.remove("B");
    e.addObject(testing::box("B", {0.2, 0.2, 0.2}, {0.3, 0.1, 0.85}));
    e.setGaze("ACHILE", Vec3(0, 0, 0.8));
    e.setGazeAt("ACHILE", "C");
    PerceptionUpdate sit;
    AgentUpdate a;
    a.id = "ACHILE";
    a.posture = sdk::Posture::Sitting;
    sit.agents.push_back({a, "posture"});
    e.apply(sit);
    e.step(1.0);
  }
  const Journal file(journal, JournalSync::Full, JournalAccess::Inspect);
  const auto steps = file.recordedPerception();
  REQUIRE(steps.size() == 2);
  CHECK(steps[1].update == 2);
  CHECK(steps[1].time == 1.0);
  const std::string& s = steps[1].step;
  INFO(s);
  CHECK(s.find("GONE") == std::string::npos);
  CHECK(s.find(R"("remove":["B"])") != std::string::npos);
  CHECK(s.find(R"("gaze":{"target":"C"})") != std::string::npos);
  CHECK(s.find(R"("posture":"sitting")") != std::string::npos);

  Engine e(Deployment{}, journaled(journal));
  REQUIRE(e.restoredScene());
  CHECK(e.entityCount() == 5);
  CHECK_FALSE(e.kindOf("GONE"));
  CHECK(e.poseOf("C")->translation().isApprox(Vec3(0, -0.2, 0.8)));
  CHECK(e.poseOf("B")->translation().isApprox(Vec3(0.3, 0.1, 0.85)));
  bool found = false;
  for (const auto& st : e.sceneState())
    if (st.id == "ACHILE") {
      found = true;
      CHECK(st.agent.posture == sdk::Posture::Sitting);
      CHECK(st.agent.gaze_entity == "C");
    } else if (st.id == "B") {
      CHECK(std::get<sdk::BoxShape>(*st.shape).size.isApprox(Vec3(0.2, 0.2, 0.2)));
    }
  CHECK(found);
}

TEST_CASE("restore: an inline mesh and a robot's joints come back, and truncating the journal restores the scene at that update",
          "[restore][journal]") {
  TempDir dir;
  const std::string journal = dir.file("robot.db");
  sdk::MeshShape tetra;
  tetra.path = "inline";
  tetra.vertices = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
  tetra.triangles = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  const std::string urdf = std::string(VANTAGE_EXAMPLES_DIR) + "/robots/panda/panda_arm.urdf";
  // The arm's links where the joints put them.
  auto links = [](const Engine& e) {
    std::vector<Vec3> out;
    for (const auto& st : e.sceneState())
      if (st.id == "PANDA")
        for (const auto& p : st.parts) out.push_back(p.pose.translation());
    return out;
  };
  std::vector<Vec3> bent;
  {
    Engine e(Deployment{}, journaled(journal));
    AgentSpec panda = testing::robot("PANDA", {-0.8, 0, 0});
    panda.urdf = urdf;
    panda.end_effectors = {"panda_link8"};
    e.addAgent(panda);
    e.addObject({"TETRA", tetra, sdk::testing::poseAt({0.1, 0, 0.8}), true});
    e.step(0.0);
    e.setJoints("PANDA", {{"panda_joint2", 30.0}});
    e.move("TETRA", sdk::testing::poseAt({0.2, 0, 0.8}));
    e.step(1.0);
    e.move("TETRA", sdk::testing::poseAt({0.3, 0, 0.8}));
    e.step(2.0);
    bent = links(e);
  }
  REQUIRE(bent.size() > 5);
  {
    Engine e(Deployment{}, journaled(journal));
    REQUIRE(e.restoredScene());
    for (const auto& st : e.sceneState()) {
      if (st.id == "TETRA") {
        const auto& m = std::get<sdk::MeshShape>(*st.shape);
        CHECK(m.vertices == tetra.vertices);
        CHECK(m.triangles == tetra.triangles);
        CHECK(st.pose.translation().isApprox(Vec3(0.3, 0, 0.8)));
      }
    }
    const auto now = links(e);
    REQUIRE(now.size() == bent.size());
    for (std::size_t i = 0; i < now.size(); ++i) CHECK(now[i].isApprox(bent[i], 1e-12));
  }
  // The operator's way back: after update 2, the scene is as it was then.
  CHECK(Journal::truncateAfter(journal, 2) == 1);
  Engine e(Deployment{}, journaled(journal));
  REQUIRE(e.restoredScene());
  CHECK(e.restoredScene()->through == 2);
  CHECK(e.poseOf("TETRA")->translation().isApprox(Vec3(0.2, 0, 0.8)));
}

TEST_CASE("restore: a recorded mesh file gone since is an error naming the journal and the file", "[restore][journal]") {
  TempDir dir;
  const std::string journal = dir.file("mesh.db");
  const std::string mesh = dir.file("bowl.obj");
  fs::copy_file(std::string(VANTAGE_EXAMPLES_DIR) + "/meshes/bowl.obj", mesh);
  {
    Engine e(Deployment{}, journaled(journal));
    sdk::MeshShape m;
    m.path = mesh;
    e.addObject({"BOWL", m, sdk::testing::poseAt({0, 0, 0.8}), true});
    e.step(0.0);
  }
  fs::remove(mesh);
  try {
    Engine e(Deployment{}, journaled(journal));
    FAIL("restored without its mesh");
  } catch (const InputError& error) {
    CHECK(error.file() == journal);
    CHECK_THAT(error.what(), Catch::Contains("bowl.obj"));
  }
}

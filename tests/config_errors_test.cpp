// Bad scenarios and deployments: a clear error naming file, line and what is wrong.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "test_support.hpp"
#include "vantage/error.hpp"
#include "vantage/host/replay.hpp"
#include "vantage/scenario.hpp"

using namespace vantage;

namespace {
struct Expectation {
  const char* file;
  int line;
  const char* message;
};

std::string dataPath(const std::string& name) { return std::string(VANTAGE_TEST_DATA_DIR) + "/" + name; }

// Loads the scenario and builds its engine; returns the error.
InputError failure(const std::string& name) {
  try {
    const Scenario s = loadScenario(dataPath(name));
    ScenarioReplay replay(s, testing::realPlugins());
  } catch (const InputError& e) {
    return e;
  }
  FAIL("no error for " << name);
  throw std::logic_error("unreachable");
}
}  // namespace

TEST_CASE("each bad input names its file and line and says what is wrong", "[config]") {
  const Expectation cases[] = {
      {"bad/unknown_key.yaml", 5, "unknown key 'colour' (allowed: id, shape, pose, movable, color)"},
      {"bad/unknown_id.yaml", 10, "steps[1].move.GHOST: no entity 'GHOST' in the scene"},
      {"bad/wrong_type.yaml", 5, "objects[0].pose.xyz[1]: expected a number, got 'zero'"},
      {"bad/nan_pose.yaml", 5, "agents[0].pose.xyz[0]: '.nan' is not a finite number"},
      {"bad/missing_mesh.yaml", 7, "no_such_mug.obj: mesh file not found"},
      {"bad/corrupt_mesh.yaml", 4, "corrupt.stl"},
      {"bad/malformed.yaml", 5, "malformed YAML"},
      {"bad/wrong_format.yaml", 1, "expected 'vantage-scenario/1', got 'vantage-scenario/2'"},
      {"bad/duplicate_id.yaml", 6, "objects[1].id: 'CUP' is already in the scene"},
      {"bad/negative_size.yaml", 4, "must be a positive size"},
      {"bad/unknown_relation.yaml", 5, "unknown relation 'isOnTop' (available: isIn, isLocatedAt, isNextTo, isOn, looksAt, pointsAt, reachable, sees)"},
      {"bad/unknown_parameter.yaml", 6, "relation 'isOn' has no parameter 'tolerence' (it has: enabled, trigger, period, isolation, deadline, contact_tolerance)"},
      {"bad/parameter_type.yaml", 5, "relations.isLocatedAt.sectors: expected one of 4 | 8, got 'four'"},
      {"bad/parameter_number.yaml", 5, "relations.isLocatedAt.near_distance: expected a number, got 'far'"},
      {"bad/shared_parameter.yaml", 7,
       "relations.isOn.contact_tolerance: 'contact_tolerance' is shared by every relation that reads it, and is "
       "already set to a different value at"},
      {"bad/parameter_range.yaml", 5, "relations.isOn.contact_tolerance: -1 is outside [0, 1]"},
      {"bad/bad_trigger.yaml", 4, "expected on_change, periodic or on_demand, got 'sometimes'"},
      {"bad/rule_unknown_predicate.yaml", 5, "rule 'heavy' uses predicate 'weighs', which no relation or rule produces"},
      {"bad/rule_writes_relation.yaml", 5, "rule 'lit' concludes 'isVisible', which relation 'sees' states"},
      {"bad/rule_builtin_name.yaml", 4, "rule 'contains' has the name of a built-in rule"},
      {"bad/period_without_periodic.yaml", 5, "relations.isOn.period: a period is used only with trigger: periodic, and this relation's trigger is on_change"},
      {"bad/joint_out_of_limits.yaml", 7, "agents[0].joints.panda_joint4: 20.00 is outside the limits of joint 'panda_joint4', [-176.00, -4.00] degrees"},
      {"bad/unknown_joint.yaml", 8, "agents[0].joints.panda_joint9: no joint 'panda_joint9' in"},
      {"bad/unknown_camera_link.yaml", 8, "agents[0].camera.link: 'panda_head' is not a link of"},
      {"bad/unknown_end_effector.yaml", 7, "agents[0].end_effectors[1]: 'panda_gripper' is not a link of"},
      {"bad/step_joint_out_of_limits.yaml", 11, "steps[0].agents.JIDO.joints.panda_joint2: 150.00 is outside the limits of joint 'panda_joint2', [-101.00, 101.00] degrees"},
      {"bad/gaze_unknown_entity.yaml", 6, "agents[0].gaze.target: no entity 'MUG' to look at"},
      {"bad/camera_fov.yaml", 7, "agents[0].camera.fov: a camera's field is below 180 degrees either way (got 270 x 45)"},
      {"bad/missing_deployment.yaml", 2, "no_such_deploy.yaml' not found"},
      {"bad/query_unknown_agent.yaml", 9, "'NOBODY' is not an agent in the scene"},
      // YAML allows a list as a key (`? [a, b]`); no field is one.
      {"bad/complex_key.yaml", 5, "relations.isOn: a key must be a name, not a list or a mapping"},
      // The file system's refusal of an over-long name is an input error, not an exception.
      {"bad/long_urdf_path.yaml", 6, "cannot be opened: File name too long"},
      {"bad/isolation_value.yaml", 5, "relations.isOn.isolation: expected in_process or process, got 'thread'"},
      {"bad/deadline_negative.yaml", 5, "relations.sees.deadline: must be greater than 0"},
  };
  for (const auto& c : cases) {
    INFO(c.file);
    const InputError e = failure(c.file);
    CHECK(e.file() == dataPath(c.file));
    CHECK(e.line() == c.line);
    CHECK_THAT(e.what(), Catch::Contains(c.message));
    CHECK_THAT(e.what(), Catch::StartsWith(dataPath(c.file) + ":"));
  }
}

TEST_CASE("a deployment file with a list as a key names the line", "[config]") {
  try {
    loadDeployment(dataPath("bad/complex_key_deployment.yaml"));
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 2);
    CHECK_THAT(e.what(), Catch::Contains("a key must be a name, not a list or a mapping"));
  }
}

TEST_CASE("enabled relations that no plugin provides are an error naming them and where plugins were looked for",
          "[config]") {
  // Only the location relations are installed here: the scenario's reachability and sees
  // settings enable relations nothing provides.
  const Scenario s = loadScenario(dataPath("future_relations.yaml"));
  Deployment d = s.deployment;
  EngineOptions only_locations;  // a folder with the four location plugins only
  only_locations.default_search_path = false;
  only_locations.plugin_paths = {VANTAGE_TEST_LOCATION_PLUGIN_DIR};
  try {
    Engine engine(d, only_locations);
    FAIL("accepted relations no plugin provides");
  } catch (const InputError& e) {
    CHECK(e.line() == 5);
    CHECK_THAT(e.what(), Catch::Contains("future_relations.yaml:5: relations 'reachable', 'sees' are enabled, but no "
                                         "loaded plugin provides it"));
    CHECK_THAT(e.what(), Catch::Contains(std::string("searched:\n  ") + VANTAGE_TEST_LOCATION_PLUGIN_DIR));
  }
  // Disabled, they are accepted; without sees, agents perceive nothing, so every model is
  // computed on the scene, which the one notice says.
  Deployment disabled = d;
  disabled.relations["reachable"].enabled = false;
  disabled.relations["sees"].enabled = false;
  const Engine without_sees(disabled, only_locations);
  REQUIRE(without_sees.notices().size() == 1);
  CHECK_THAT(without_sees.notices()[0], Catch::Contains("beliefs: relation 'sees' does not run, so every agent's model is "
                                                        "computed on the one scene (beliefs: shared)"));
  CHECK_FALSE(without_sees.perAgentBeliefs());
  // With every plugin installed, the same scenario runs them with its settings.
  ScenarioReplay replay(s, testing::realPlugins());
  CHECK(replay.engine().notices().empty());
  const StepOutcome out = replay.run(0);
  CHECK(out.notices.empty());
  CHECK(testing::changed(out.changes, FactChange::Op::Add, "ACHILE", "CUP", "isReachable", "false-"));
}

TEST_CASE("an engine that finds no relation plugin at all says so, with the directories searched", "[config]") {
  const std::string empty = std::string(VANTAGE_TEST_LOCATION_PLUGIN_DIR) + "/../no_plugins_here";
  std::filesystem::create_directories(empty);
  EngineOptions nowhere;
  nowhere.default_search_path = false;
  nowhere.plugin_paths = {empty};
  try {
    Engine engine(Deployment{}, nowhere);
    FAIL("an engine without relations started");
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Catch::Contains("no relation plugin was found"));
    CHECK_THAT(e.what(), Catch::Contains(empty));
    CHECK_THAT(e.what(), Catch::Contains("VANTAGE_PLUGIN_PATH"));
  }
}

TEST_CASE("the example scenarios and deployments are valid", "[config]") {
  for (const auto& name : {"tabletop.yaml", "paper_fig5.yaml", "paper_fig6.yaml"}) {
    INFO(name);
    const Scenario s = loadScenario(std::string(VANTAGE_EXAMPLES_DIR) + "/" + name);
    CHECK_NOTHROW(ScenarioReplay(s, testing::realPlugins()));
  }
}

TEST_CASE("every YAML example in the docs loads", "[config][docs]") {
  // Each ```yaml block of README.md, docs/*.md and the plugins' READMEs, written to a file of
  // its own and loaded as what its format line says.
  namespace fs = std::filesystem;
  const fs::path root = fs::path(VANTAGE_EXAMPLES_DIR).parent_path();
  std::vector<fs::path> pages{root / "README.md"};
  for (const auto& dir : {root / "docs", root / "plugins"})
    for (const auto& entry : fs::recursive_directory_iterator(dir))
      if (entry.path().extension() == ".md") pages.push_back(entry.path());
  const fs::path scratch = fs::temp_directory_path() / ("vantage_docs_yaml_" + std::to_string(::getpid()));
  fs::create_directories(scratch);
  // Paths in the examples are relative to examples/, as the examples' own files are.
  for (const char* dir : {"robots", "meshes"}) fs::create_directory_symlink(fs::path(VANTAGE_EXAMPLES_DIR) / dir, scratch / dir);
  int blocks = 0;
  for (const auto& page : pages) {
    std::ifstream in(page);
    std::string line, block;
    bool inside = false;
    int start = 0, number = 0;
    while (std::getline(in, line)) {
      ++number;
      if (!inside && line == "```yaml") {
        inside = true;
        block.clear();
        start = number;
      } else if (inside && line == "```") {
        inside = false;
        ++blocks;
        INFO(page.string() << ":" << start);
        const fs::path file = scratch / ("block" + std::to_string(blocks) + ".yaml");
        std::ofstream(file) << block;
        if (block.find("vantage-deployment/1") != std::string::npos) {
          const Deployment d = loadDeployment(file.string());
          CHECK_NOTHROW(Engine(d, testing::realPlugins()));
        } else {
          const Scenario s = loadScenario(file.string());
          CHECK_NOTHROW(ScenarioReplay(s, testing::realPlugins()));
        }
      } else if (inside) {
        block += line + "\n";
      }
    }
  }
  fs::remove_all(scratch);
  CHECK(blocks >= 1);
}

TEST_CASE("settings given again override key by key, and the later place is reported", "[config]") {
  Deployment base;
  base.history = HistorySetting{3600.0, 1000u, std::nullopt, 200u, {"deploy.yaml", 4}};
  base.meshes = MeshSetting{};
  base.meshes->max_vertices = 100;
  base.meshes->cpu_seconds = 2.0;
  base.beliefs = BeliefSetting{};
  base.beliefs->seen_ratio = 0.5;
  RelationSetting sees;
  sees.name = "sees";
  sees.trigger = sdk::Trigger::Periodic;
  sees.period = 0.5;
  base.relations["sees"] = sees;

  Deployment over;
  over.history = HistorySetting{std::nullopt, std::nullopt, 50u, std::nullopt, {"scenario.yaml", 9}};
  over.meshes = MeshSetting{};
  over.meshes->cpu_seconds = 5.0;
  over.beliefs = BeliefSetting{};
  over.beliefs->gone_after = 7;
  RelationSetting isolated;
  isolated.name = "sees";
  isolated.isolation = Isolation::Process;
  isolated.deadline = 2.0;
  over.relations["sees"] = isolated;

  base.merge(over);
  CHECK(base.history->keep_seconds == 3600.0);
  CHECK(base.history->keep_periods == 1000u);
  CHECK(base.history->keep_updates == 50u);
  CHECK(base.history->snapshot_every == 200u);
  CHECK(base.history->where.file == "scenario.yaml");
  CHECK(base.history->where.line == 9);
  CHECK(base.meshes->max_vertices == 100u);
  CHECK(base.meshes->cpu_seconds == 5.0);
  CHECK(base.beliefs->seen_ratio == 0.5);
  CHECK(base.beliefs->gone_after == 7);
  const RelationSetting& merged = base.relations.at("sees");
  CHECK(merged.trigger == sdk::Trigger::Periodic);
  CHECK(merged.period == 0.5);
  CHECK(merged.isolation == Isolation::Process);
  CHECK(merged.deadline == 2.0);
  // A section the first did not have is taken whole.
  Deployment empty;
  empty.merge(over);
  CHECK(empty.history->keep_updates == 50u);
  CHECK_FALSE(empty.history->keep_seconds);
}

TEST_CASE("an object's colour is red, green and blue from 0 to 1, checked at its line", "[config]") {
  namespace fs = std::filesystem;
  const fs::path file = fs::temp_directory_path() / ("vantage_color_" + std::to_string(::getpid()) + ".yaml");
  auto scenario = [&](const std::string& color) {
    std::ofstream(file) << "format: vantage-scenario/1\n"
                           "objects:\n"
                           "  - id: MUG\n"
                           "    shape: {box: [0.1, 0.1, 0.1]}\n"
                           "    pose: {xyz: [0, 0, 0.8]}\n"
                           "    color: " << color << "\n";
    return file.string();
  };
  CHECK(*loadScenario(scenario("[1.0, 0.4, 0.7]")).objects[0].color == Vec3(1.0, 0.4, 0.7));
  for (const auto& [color, says] : std::vector<std::pair<std::string, std::string>>{
           {"[1.0, 0.4, 1.7]", "a colour is [red, green, blue], each from 0 to 1"}, {"[1, 0]", "expected a list of 3 numbers"}, {"pink", "expected a list of 3 numbers"}}) {
    try {
      loadScenario(scenario(color));
      FAIL("accepted " << color);
    } catch (const InputError& e) {
      CHECK(e.line() == 6);
      CHECK_THAT(e.what(), Catch::Contains("objects[0].color: " + says));
    }
  }
  fs::remove(file);
}

TEST_CASE("a mesh given inline in a scenario is read as vantage.v1 takes it, and checked at its line", "[config]") {
  namespace fs = std::filesystem;
  const fs::path file = fs::temp_directory_path() / ("vantage_inline_mesh_" + std::to_string(::getpid()) + ".yaml");
  auto scenario = [&](const std::string& mesh) {
    std::ofstream(file) << "format: vantage-scenario/1\n"
                           "objects:\n"
                           "  - id: TETRA\n"
                           "    shape: {mesh: " << mesh << "}\n"
                           "    pose: {xyz: [0, 0, 0.8]}\n";
    return file.string();
  };
  const Scenario s = loadScenario(scenario("{vertices: [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], triangles: [[0, 1, 2]]}"));
  REQUIRE(s.objects.size() == 1);
  const auto& m = std::get<sdk::MeshShape>(s.objects[0].shape);
  CHECK(m.vertices.size() == 3);
  CHECK(m.triangles.size() == 1);
  CHECK(m.vertices[1] == Vec3(0.1, 0, 0));
  CHECK_NOTHROW(ScenarioReplay(s, testing::realPlugins()));
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"{vertices: [[0, 0, 0], [0.1, 0, 0]], triangles: [[0, 1, 2]]}", "objects[0].shape.mesh.triangles[0]: expected a vertex index below 2"},
      {"{vertices: [[0, 0, 0]], triangles: [[0, 0]]}", "objects[0].shape.mesh.triangles[0]: expected 3 vertex indices"},
      {"{vertices: [[0, 0, 1e9]], triangles: [[0, 0, 0]]}", "objects[0].shape.mesh.vertices[0]: a vertex lies within"},
      {"{vertices: [[0, 0, 0]]}", "objects[0].shape.mesh: an inline mesh gives 'vertices' and 'triangles'"},
      {"{points: []}", "unknown key 'points'"},
  };
  for (const auto& [mesh, says] : bad) {
    INFO(mesh);
    try {
      loadScenario(scenario(mesh));
      FAIL("accepted");
    } catch (const InputError& e) {
      CHECK(e.line() == 4);
      CHECK_THAT(e.what(), Catch::Contains(says));
    }
  }
  fs::remove(file);
}

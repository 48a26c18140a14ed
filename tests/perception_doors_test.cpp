// One perception model, one check: the same mistake gets the same words, named by its field,
// from the C++ API, a live host's update and a scenario file.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "protocol.hpp"
#include "vantage/bounds.hpp"
#include "vantage/engine.hpp"
#include "vantage/error.hpp"
#include "vantage/host/replay.hpp"
#include "vantage/scenario.hpp"

using namespace vantage;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vantage-doors-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

}  // namespace

TEST_CASE("the same out-of-range value is refused in the same words at every door", "[perception][bounds]") {
  for (const double height : {1e308, 18446744073709551616.0, 5e-324, 1e-300, 10.0, 0.3}) {
    INFO("height " << height);
    const std::string words = bounds::humanHeight(height);
    REQUIRE(!words.empty());
    // The C++ API.
    Engine api;
    AgentSpec giant;
    giant.id = "GIANT";
    giant.state.height = height;
    try {
      api.addAgent(giant);
      FAIL("the API took it");
    } catch (const UsageError& e) {
      CHECK(e.field() == "agent 'GIANT'.height");
      CHECK_THAT(e.message(), Catch::Contains(words));
    }
    // The live protocol.
    std::ostringstream number;
    number.precision(17);
    number << height;
    const std::string text = R"({"op":"update","add":[{"id":"GIANT","kind":"human","height":)" + number.str() + "}]}";
    const serve::ParsedUpdate p = serve::parseUpdate(serve::parseMessage(text), api, {}, ".");
    try {
      api.apply(p.update);
      FAIL("the protocol took it");
    } catch (const UsageError& e) {
      CHECK(e.field() == "add[0].height");
      CHECK_THAT(e.message(), Catch::Contains(words));
    }
    // A scenario file: the same words, at the line.
    const fs::path file = scratch("giant.yaml");
    std::ofstream(file) << "format: vantage-scenario/1\nagents:\n  - id: GIANT\n    kind: human\n    pose: {xyz: [0, 0, 0]}\n"
                        << "    height: " << number.str() << "\n";
    try {
      loadScenario(file.string());
      FAIL("the scenario took it");
    } catch (const InputError& e) {
      CHECK(e.line() == 6);
      CHECK_THAT(e.what(), Catch::Contains("agents[0].height: " + words));
    }
  }
  // The rest of the ranges, at the API and the protocol alike.
  const std::pair<const char*, const char*> refused[] = {
      {R"({"id":"BALL","shape":{"sphere":1e300}})", "must be a positive size up to 20000 m, not 1e+300"},
      {R"({"id":"world","shape":{"sphere":0.1}})", "'world' is the world frame"},
      {R"({"id":"true","shape":{"sphere":0.1}})", "'true' is a value facts use"},
      {R"({"id":"P","kind":"human","pointing":{"hand":"middle","target":[1,0,1]}})", "a human points with 'left' or 'right', not 'middle'"},
  };
  for (const auto& [add, words] : refused) {
    INFO(add);
    Engine e;
    try {
      e.apply(serve::parseUpdate(serve::parseMessage(std::string(R"({"op":"update","add":[)") + add + "]}"), e, {}, ".").update);
      FAIL("accepted");
    } catch (const UsageError& err) {
      CHECK_THAT(err.message(), Catch::Contains(words));
    }
    CHECK(e.entityCount() == 0);
  }
  // A step of a scenario past the bounds: refused by check at its line, as run would.
  const fs::path file = scratch("big_sphere.yaml");
  std::ofstream(file) << "format: vantage-scenario/1\nobjects: []\nsteps:\n  - at: 1\n    label: grow\n    add:\n"
                      << "      - id: BALL\n        shape: {sphere: 1e300}\n        pose: {xyz: [0, 0, 1]}\n";
  try {
    loadScenario(file.string());
    FAIL("accepted");
  } catch (const InputError& e) {
    CHECK(e.line() == 8);
    CHECK_THAT(e.what(), Catch::Contains("sphere: must be a positive size up to 20000 m"));
  }
}

TEST_CASE("one mistake in perception gets one error, named by its field, from a scenario step and a live update alike",
          "[perception]") {
  // The scene every case starts from: a robot with its URDF, a person, a mug.
  const std::string urdf = std::string(VANTAGE_EXAMPLES_DIR) + "/robots/panda/panda_arm.urdf";
  const std::string scene = "format: vantage-scenario/1\nagents:\n"
                            "  - {id: JIDO, kind: robot, pose: {xyz: [0, 0, 0]}, urdf: " + urdf + "}\n"
                            "  - {id: BOB, kind: human, pose: {xyz: [2, 0, 0]}}\n"
                            "objects:\n  - {id: MUG, shape: {sphere: 0.05}, pose: {xyz: [1, 0, 1]}}\nsteps:\n  - at: 1\n";
  struct Case {
    const char* step;        // the step's perception, in the scenario's syntax (line 9 onwards)
    const char* update;      // the same, as a vantage.v1 update's fields
    const char* step_field;  // the field the scenario's error names
    const char* live_field;  // the field the live host's error names
    const char* words;
  };
  const Case cases[] = {
      {"    agents: {JIDO: {joints: {panda_joint2: 150}}}", R"("agents":{"JIDO":{"joints":{"panda_joint2":150}}})",
       "steps[0].agents.JIDO.joints.panda_joint2", "agents.JIDO.joints.panda_joint2",
       "150.00 is outside the limits of joint 'panda_joint2', [-101.00, 101.00] degrees"},
      {"    agents: {JIDO: {joints: {elbow: 10}}}", R"("agents":{"JIDO":{"joints":{"elbow":10}}})",
       "steps[0].agents.JIDO.joints.elbow", "agents.JIDO.joints.elbow", "no joint 'elbow' in"},
      {"    agents: {BOB: {joints: {panda_joint2: 10}}}", R"("agents":{"BOB":{"joints":{"panda_joint2":10}}})",
       "steps[0].agents.BOB.joints", "agents.BOB.joints", "'BOB' is not a robot: it has no joints"},
      {"    agents: {JIDO: {posture: sitting}}", R"("agents":{"JIDO":{"posture":"sitting"}})", "steps[0].agents.JIDO.posture",
       "agents.JIDO.posture", "'JIDO' is not a human: only a human has a posture"},
      {"    agents: {BOB: {pointing: {hand: middle, target: [1, 0, 1]}}}",
       R"("agents":{"BOB":{"pointing":{"hand":"middle","target":[1,0,1]}}})", "steps[0].agents.BOB.pointing.hand",
       "agents.BOB.pointing.hand", "a human points with 'left' or 'right', not 'middle'"},
      {"    agents: {BOB: {gaze: {target: GHOST}}}", R"("agents":{"BOB":{"gaze":{"target":"GHOST"}}})",
       "steps[0].agents.BOB.gaze.target", "agents.BOB.gaze.target", "no entity 'GHOST' to look at"},
      {"    agents: {GHOST: {gaze: {target: MUG}}}", R"("agents":{"GHOST":{"gaze":{"target":"MUG"}}})",
       "steps[0].agents.GHOST", "agents.GHOST", "no agent 'GHOST' in the scene"},
      {"    remove: [GHOST]", R"("remove":["GHOST"])", "steps[0].remove[0]", "remove[0]", "no entity 'GHOST' in the scene"},
      {"    add: [{id: MUG, shape: {sphere: 0.05}, pose: {xyz: [0, 1, 1]}}]",
       R"("add":[{"id":"MUG","shape":{"sphere":0.05}}])", "steps[0].add[0].id", "add[0].id", "'MUG' is already in the scene"},
      {"    add: [{id: R2, kind: robot, pose: {xyz: [0, 2, 0]}, camera: {fov: [270, 45]}}]",
       R"("add":[{"id":"R2","kind":"robot","camera":{"fov":[270,45]}}])", "steps[0].add[0].camera.fov", "add[0].camera.fov",
       "a camera's field is below 180 degrees either way (got 270 x 45)"},
      {"    add: [{id: R2, kind: robot, pose: {xyz: [0, 2, 0]}, camera: {fov: [40, 30], foa: [50, 20]}}]",
       R"("add":[{"id":"R2","kind":"robot","camera":{"fov":[40,30],"foa":[50,20]}}])", "steps[0].add[0].camera.foa",
       "add[0].camera.foa", "the field of attention lies within the field of view (40 x 30 degrees)"},
      {"    add: [{id: R2, kind: robot, pose: {xyz: [0, 2, 0]}, joints: {panda_joint2: 10}}]",
       R"("add":[{"id":"R2","kind":"robot","joints":{"panda_joint2":10}}])", "steps[0].add[0].joints", "add[0].joints",
       "joints need the robot's 'urdf'"},
      {"    add: [{id: KID, kind: human, pose: {xyz: [0, 2, 0]}, height: 0.3}]",
       R"("add":[{"id":"KID","kind":"human","height":0.3}])", "steps[0].add[0].height", "add[0].height",
       "a human's height is from 0.5 to 2.5 m, not 0.3"},
  };
  for (const auto& c : cases) {
    INFO(c.update);
    // The live host: the update read against the scenario's scene.
    ScenarioReplay live(loadScenario(
        [&] {
          const fs::path file = scratch("doors_scene.yaml");
          std::ofstream(file) << scene;
          return file.string();
        }()));
    Engine& engine = live.engine();
    const std::size_t before = engine.entityCount();
    std::string live_words;
    try {
      engine.apply(serve::parseUpdate(serve::parseMessage(std::string(R"({"op":"update",)") + c.update + "}"), engine, {}, ".").update);
      FAIL("the live host took it");
    } catch (const UsageError& e) {
      CHECK(e.field() == c.live_field);
      live_words = e.message();
    }
    CHECK_THAT(live_words, Catch::Contains(c.words));
    CHECK(engine.entityCount() == before);  // nothing applied
    // The scenario step: the same words, its field, its line.
    const fs::path file = scratch("doors.yaml");
    std::ofstream(file) << scene << c.step << "\n";
    try {
      loadScenario(file.string());
      FAIL("the scenario took it");
    } catch (const InputError& e) {
      CHECK(e.line() == 9);
      CHECK(std::string(e.what()) == file.string() + ":9: " + c.step_field + ": " + live_words);
    }
  }
}

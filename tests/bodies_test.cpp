// Agents' bodies and meshes: the Panda from its URDF, its own arm hiding an object, URDF and
// mesh errors, and the mesh formats read through assimp.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "test_support.hpp"
#include "vantage/host/replay.hpp"
#include "vantage/scenario.hpp"
#include "vantage/error.hpp"

using namespace vantage;
using namespace vantage::testing;

namespace {
const std::string kPanda = std::string(VANTAGE_EXAMPLES_DIR) + "/robots/panda/panda_arm.urdf";
std::string data(const std::string& name) { return std::string(VANTAGE_TEST_DATA_DIR) + "/" + name; }

// The Panda at the origin, a camera on its base 0.5 m behind and 0.8 m up, looking ahead.
AgentSpec panda(std::map<std::string, double> joints = {}) {
  AgentSpec a = robot("JIDO", {0, 0, 0});
  a.urdf = kPanda;
  a.joints = std::move(joints);
  CameraSpec camera;
  camera.link = "panda_link0";
  camera.offset = sdk::testing::poseAt({-0.5, 0, 0.8});
  a.camera = camera;
  a.end_effectors = {"panda_link8"};
  return a;
}

std::string visibility(const Engine& e, const std::string& object, std::vector<std::string>* occluders = nullptr) {
  for (const auto& f : e.facts("JIDO"))
    if (f.subject == object && f.predicate == "isVisible") {
      for (const auto& [k, v] : f.measurement)
        if (k == "occluders" && occluders) *occluders = std::get<std::vector<std::string>>(v);
      return f.object;
    }
  return "";
}
}  // namespace

TEST_CASE("the Panda loads from its URDF with its meshes, and its own arm hides what is behind it", "[bodies]") {
  Engine e({}, realPlugins());
  e.addAgent(panda());
  e.addObject(box("CUP", {0.08, 0.08, 0.1}, {1.5, 0, 0.8}));
  e.step(0);
  // Straight up (all joints at 0), links 3 and 4 stand across the camera's line of sight.
  std::vector<std::string> occluders;
  CHECK(visibility(e, "CUP", &occluders) == "false");
  CHECK(occluders == std::vector<std::string>{"JIDO"});
  // Shoulder pitched forward and the elbow folded: the arm leaves the line of sight.
  e.setJoints("JIDO", {{"panda_joint2", -90}, {"panda_joint4", -150}});
  const auto changes = e.step(1);
  CHECK(changed(changes, FactChange::Op::Add, "JIDO", "CUP", "isVisible", "true"));
  CHECK_THROWS_WITH(e.setJoints("JIDO", {{"panda_joint9", 0}}), Catch::Contains("no joint 'panda_joint9'"));
}

TEST_CASE("robot specs must name what the URDF has", "[bodies]") {
  Engine e({}, realPlugins());
  AgentSpec bad = panda({{"elbow", 10}});
  CHECK_THROWS_WITH(e.addAgent(bad), Catch::Contains("panda_arm.urdf") && Catch::Contains("no joint 'elbow'"));
  bad = panda();
  bad.camera->link = "head_camera";
  CHECK_THROWS_WITH(e.addAgent(bad), Catch::Contains("camera.link: 'head_camera' is not a link of"));
  bad = panda();
  bad.end_effectors = {"gripper"};
  CHECK_THROWS_WITH(e.addAgent(bad), Catch::Contains("end_effectors[0]: 'gripper' is not a link of"));
  CHECK(e.step(0).empty());  // nothing was added
}

TEST_CASE("malformed or unsupported URDF gives a clear error naming the file and element", "[bodies]") {
  const std::pair<const char*, const char*> cases[] = {
      {"urdf/malformed.urdf", "does not match the element it closes"},
      {"urdf/missing_link.urdf", "upper_arm"},
      {"urdf/loop.urdf", "closes a cycle of joints"},
      {"urdf/unknown_joint_type.urdf", "helical"},
      {"urdf/floating_joint.urdf", "joint 'free': type not supported"},
      {"urdf/missing_mesh.urdf", "link 'base' visual"},
      {"urdf/package_uri.urdf", "package://my_robot/meshes/base.stl' is not supported"},
      {"urdf/no_such_file.urdf", "URDF file not found"},
  };
  Engine e({}, realPlugins());
  e.addObject(box("CUP", {0.08, 0.08, 0.1}, {1.5, 0, 0.8}));
  for (const auto& [file, message] : cases) {
    INFO(file);
    AgentSpec a = robot("R2", {0, 0, 0});
    a.urdf = data(file);
    try {
      e.addAgent(a);
      FAIL("no error");
    } catch (const InputError& err) {
      CHECK(err.file() == data(file));
      CHECK_THAT(err.what(), Catch::Contains(message));
    }
  }
  // The rest of the scene stays, and the engine goes on.
  e.step(0);
  CHECK(e.models().empty());
  e.addAgent(human("ACHILE", {0, 0, 0}));
  e.step(1);
  CHECK(hasFact(e.facts("ACHILE"), "CUP", "isVisible", "true"));
}

TEST_CASE("OBJ, STL, COLLADA and glTF meshes load - missing, empty and corrupt ones are clear errors", "[bodies]") {
  Engine e({}, realPlugins());
  e.addAgent(human("ACHILE", {0, 0, 0}));
  double y = -0.6;
  for (const char* file : {"cube.obj", "cube.stl", "cube.dae", "cube.gltf"}) {
    INFO(file);
    const std::string id = std::string("CUBE_") + std::string(file).substr(5);
    std::string name = id;
    for (auto& c : name)
      if (c == '.') c = '_';
    ObjectSpec o{name, sdk::MeshShape{data(std::string("meshes/") + file), 0.1, {}, {}}, sdk::testing::poseAt({2, y, 1.6}), true};
    REQUIRE_NOTHROW(e.addObject(o));
    y += 0.4;
  }
  for (const auto& [file, message] : std::vector<std::pair<std::string, std::string>>{
           {"meshes/none.obj", "mesh file not found"}, {"meshes/empty.obj", "no triangles"},
           {"meshes/corrupt.stl", "cannot read mesh"}}) {
    INFO(file);
    ObjectSpec o{"BAD", sdk::MeshShape{data(file), 1.0, {}, {}}, Pose::Identity(), true};
    CHECK_THROWS_WITH(e.addObject(o), Catch::Contains(data(file)) && Catch::Contains(message));
  }
  e.step(0);
  const auto facts = e.facts("ACHILE");
  for (const char* id : {"CUBE_obj", "CUBE_stl", "CUBE_dae", "CUBE_gltf"}) {
    INFO(id);
    CHECK(hasFact(facts, id, "isVisible", "true"));
    CHECK(hasFact(facts, id, "isLocatedAt", "front"));
  }
  CHECK_FALSE(hasFact(facts, "BAD", "isVisible", "true"));
}

TEST_CASE("the Panda reaches what is within its arm's length in free space, not beyond", "[bodies][reachable]") {
  Engine e({}, realPlugins());
  e.addAgent(panda({{"panda_joint4", -90}}));
  e.addObject({"NEAR", sdk::SphereShape{0.03}, sdk::testing::poseAt({0.45, 0.1, 0.5}), true});
  e.addObject({"HIGH", sdk::SphereShape{0.03}, sdk::testing::poseAt({0.1, -0.2, 1.0}), true});
  e.addObject({"FAR", sdk::SphereShape{0.03}, sdk::testing::poseAt({1.6, 0, 0.5}), true});
  e.step(0);
  CHECK(changed(e.query("reachable", "JIDO", "NEAR", 1), FactChange::Op::Add, "JIDO", "NEAR", "isReachable", "true"));
  CHECK(changed(e.query("reachable", "JIDO", "HIGH", 1), FactChange::Op::Add, "JIDO", "HIGH", "isReachable", "true"));
  CHECK(changed(e.query("reachable", "JIDO", "FAR", 1), FactChange::Op::Add, "JIDO", "FAR", "isReachable", "false-"));
  // A box around the near target: in reach only through it.
  e.addObject({"CASE", sdk::BoxShape{Vec3(0.2, 0.2, 0.2)}, sdk::testing::poseAt({0.45, 0.1, 0.5}), true});
  e.step(2);
  const auto changes = e.query("reachable", "JIDO", "NEAR", 3);
  CHECK(changed(changes, FactChange::Op::Add, "JIDO", "NEAR", "isReachable", "false+"));
}

TEST_CASE("looking at and pointing at the same object: focusesOn, inferred, and gone when one stops", "[bodies][kb]") {
  Engine e({}, realPlugins());
  AgentSpec achile = human("ACHILE", {0, 0, 0});
  achile.state.gaze_target = Vec3(1.2, -0.3, 1.0);
  e.addAgent(achile);
  e.addObject(box("CUP", {0.1, 0.1, 0.1}, {1.2, -0.3, 1.0}));
  e.step(0);
  CHECK(hasFact(e.facts("ACHILE"), "ACHILE", "looksAt", "CUP"));
  CHECK_FALSE(hasFact(e.facts("ACHILE"), "ACHILE", "focusesOn", "CUP"));
  e.setPointing("ACHILE", sdk::Pointing{"right", Vec3(1.2, -0.3, 1.0)});
  auto changes = e.step(1);
  CHECK(changed(changes, FactChange::Op::Add, "ACHILE", "ACHILE", "pointsAt", "CUP"));
  CHECK(changed(changes, FactChange::Op::Add, "ACHILE", "ACHILE", "focusesOn", "CUP"));
  e.setGaze("ACHILE", Vec3(0, 2, 1.6));  // looks away, still pointing
  changes = e.step(2);
  CHECK(changed(changes, FactChange::Op::Remove, "ACHILE", "ACHILE", "looksAt", "CUP"));
  CHECK(changed(changes, FactChange::Op::Remove, "ACHILE", "ACHILE", "focusesOn", "CUP"));
}

TEST_CASE("the surface an object rests on does not hide it: resting and lifted by 1 mm look the same", "[bodies][sees]") {
  // A person at a counter looking down at a box, a cylinder and a bowl (a mesh) standing on
  // it. Rays that meet the counter at the contact, within a centimetre of the object's own
  // surface, are the object's.
  struct Shown {
    double ratio = -1;
    std::vector<std::string> occluders;
  };
  auto look = [](double lift) {
    const auto dir = std::filesystem::temp_directory_path() / ("vantage_contact_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const auto file = dir / "counter.yaml";
    auto z = [&](double half) { return std::to_string(0.9 + half + lift); };
    std::ofstream(file) << "format: vantage-scenario/1\n"
                        << "agents:\n  - {id: BOB, kind: human, pose: {xyz: [0, 0, 0]}, gaze: {target: [0.7, 0, 0.9]}}\n"
                        << "objects:\n"
                        << "  - {id: COUNTER, shape: {box: [0.6, 1.6, 0.9]}, pose: {xyz: [0.9, 0, 0.45]}, movable: false}\n"
                        << "  - {id: BOX, shape: {box: [0.12, 0.12, 0.12]}, pose: {xyz: [0.75, -0.3, " << z(0.06) << "]}}\n"
                        << "  - {id: CAN, shape: {cylinder: [0.04, 0.12]}, pose: {xyz: [0.75, 0.3, " << z(0.06) << "]}}\n"
                        << "  - {id: BOWL, shape: {mesh: " << VANTAGE_EXAMPLES_DIR << "/meshes/bowl.obj}, pose: {xyz: [0.75, 0, "
                        << z(0.035) << "]}}\n"
                        << "steps:\n  - {at: 0}\n";
    ScenarioReplay replay(loadScenario(file.string()), realPlugins());
    replay.run(0);
    std::filesystem::remove_all(dir);
    std::map<std::string, Shown> out;
    for (const auto& f : replay.engine().facts("BOB")) {
      if (f.predicate != "isVisible") continue;
      for (const auto& [k, v] : f.measurement) {
        if (k == "ratio") out[f.subject].ratio = std::get<double>(v);
        if (k == "occluders") out[f.subject].occluders = std::get<std::vector<std::string>>(v);
      }
    }
    return out;
  };
  const auto resting = look(0.0), lifted = look(0.001);
  for (const char* object : {"BOX", "CAN", "BOWL"}) {
    INFO(object << ": resting " << resting.at(object).ratio << ", lifted " << lifted.at(object).ratio);
    CHECK(resting.at(object).ratio == Approx(lifted.at(object).ratio).margin(0.02));
    CHECK(resting.at(object).ratio > 0.9);
    const auto& occluders = resting.at(object).occluders;
    CHECK(std::find(occluders.begin(), occluders.end(), "COUNTER") == occluders.end());
  }
}

TEST_CASE("a gaze or pointing target named by entity follows the entity as it moves", "[bodies]") {
  Engine e({}, realPlugins());
  e.addAgent(human("BOB", {0, 0, 0}));
  e.addObject(box("MUG", {0.08, 0.08, 0.1}, {1.0, 0.0, 0.9}));
  e.addObject(box("PLATE", {0.2, 0.2, 0.02}, {1.0, 0.0, 0.6}));
  e.step(0);
  e.setGazeAt("BOB", "MUG");
  e.setPointing("BOB", sdk::Pointing{"right", Vec3::Zero(), "MUG"});
  e.step(1);
  auto holds = [&](const std::string& p, const std::string& o) {
    for (const auto& f : e.facts("BOB"))
      if (f.subject == "BOB" && f.predicate == p && f.object == o) return true;
    return false;
  };
  CHECK(holds("looksAt", "MUG"));
  CHECK(holds("pointsAt", "MUG"));
  // Carried far to the left and up: a point target would be left behind; this one follows.
  e.move("MUG", sdk::testing::poseAt({0.3, 1.2, 1.5}));
  e.step(2);
  CHECK(holds("looksAt", "MUG"));
  CHECK(holds("pointsAt", "MUG"));
  CHECK_FALSE(holds("looksAt", "PLATE"));
  CHECK_THROWS_WITH(e.setGazeAt("BOB", "GHOST"), Catch::Contains("no entity 'GHOST' to look at"));
}

TEST_CASE("a human's pose is the floor point under the pelvis, standing or sitting", "[bodies]") {
  // Standing, the feet are under it; sitting, the pelvis rests on a seat above it and the
  // knees and feet are ahead. The upper body stays where it is when the posture changes.
  for (const char* posture : {"standing", "sitting"}) {
    INFO(posture);
    Engine e({}, realPlugins());
    AgentSpec bob = human("BOB", {2.0, 1.0, 0}, 90);  // facing +y
    bob.state.posture = std::string(posture) == "sitting" ? sdk::Posture::Sitting : sdk::Posture::Standing;
    e.addAgent(bob);
    e.step(0);
    std::map<std::string, Vec3> at;
    for (const auto& s : e.sceneState())
      if (s.id == "BOB")
        for (const auto& p : s.parts) at[p.name] = p.pose.translation();
    CHECK(at.at("torso").head<2>().isApprox(Vec3(2.0, 1.0, 0).head<2>(), 1e-9));
    CHECK(at.at("head").head<2>().isApprox(Vec3(2.0, 1.0, 0).head<2>(), 1e-9));
    const double forward = at.at("l_foot").y() - 1.0;  // along the facing direction
    if (bob.state.posture == sdk::Posture::Sitting) CHECK(forward > 0.4);  // the feet under the knees, ahead
    else CHECK(forward < 0.15);                                            // the feet under the body
  }
}

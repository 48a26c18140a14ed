// The live host's `update` message, as a client sends it: JSON parsed strictly, read against the
// scene (parseUpdate, the protocol's one reader of entities, transforms and agents), applied
// and stepped on an engine with the shipped relations. Malformed JSON is the "bad_json"
// answer; every other refusal must be an UpdateError naming its field (or an InputError
// naming a file): anything else reaches the client as "internal" and is a finding.
#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "protocol.hpp"
#include "vantage/engine.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace {

using vantage::sdk::testing::poseAt;

// A table scene: what the messages move, remove, look at and point at.
void tableScene(vantage::Engine& e) {
  vantage::AgentSpec human;
  human.id = "ACHILE";
  human.pose = poseAt({0.9, 0, 0});
  e.addAgent(human);
  vantage::AgentSpec robot;
  robot.id = "JIDO";
  robot.kind = vantage::EntityKind::Robot;
  robot.pose = poseAt({-0.9, 0, 0});
  e.addAgent(robot);
  e.addObject({"TABLE", vantage::sdk::BoxShape{vantage::Vec3(1.2, 0.8, 0.05)}, poseAt({0, 0, 0.725}), false});
  e.addObject({"CUP", vantage::sdk::BoxShape{vantage::Vec3(0.08, 0.08, 0.1)}, poseAt({0.1, -0.2, 0.8}), true});
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vantage::serve::Json msg;
  try {
    msg = vantage::serve::parseMessage(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const std::invalid_argument&) {
    return 0;  // answered "bad_json": malformed, a key given twice, or nested too deep
  }
  return vantage::fuzz::expectOnlyInputErrors([&] {
    vantage::Engine engine;
    tableScene(engine);
    engine.step(0.0);
    const vantage::serve::ParsedUpdate p =
        vantage::serve::parseUpdate(msg, engine, vantage::serve::FrameConvention{}, vantage::fuzz::scratch().string());
    engine.apply(p.update);
    const double time = p.time ? *p.time : 1.0;
    if (time >= engine.lastTime()) engine.step(time);
  });
}

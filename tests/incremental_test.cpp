// Incremental evaluation equals full recomputation, over seeded random perception.
#include <catch2/catch.hpp>
#include <vantage/diagnostics.hpp>

#include <algorithm>
#include <functional>
#include <random>
#include <sstream>
#include <variant>
#include <set>

#include "test_support.hpp"

using namespace vantage;
using namespace vantage::testing;

namespace {
std::set<std::string> allFacts(const Engine& e) {
  std::set<std::string> out;
  for (const auto& m : e.models())
    for (const auto& f : e.facts(m))
      out.insert(m + "|" + f.subject + " " + f.predicate + " " + f.object + (f.inferred ? " (inferred)" : ""));
  return out;
}

struct World {
  std::map<std::string, ObjectSpec> objects;
  std::map<std::string, AgentSpec> agents;
};

Deployment sharedBeliefs() {
  Deployment d;
  d.beliefs = BeliefSetting{};
  d.beliefs->mode = BeliefSetting::Mode::Shared;
  return d;
}

// A fresh engine that is told only the current state, stepped once (every model computed on
// the scene: with per-agent beliefs a fresh engine's agents would know only what they see now).
std::set<std::string> fromScratch(const World& w) {
  Engine e(sharedBeliefs(), realPlugins());
  for (const auto& [id, a] : w.agents) e.addAgent(a);
  for (const auto& [id, o] : w.objects) e.addObject(o);
  e.step(0);
  return allFacts(e);
}

// Seeded random perception: objects moved, removed, added; Achile looks and points around;
// both agents walk. After every step, @p check(engine, world, step).
void randomPerception(unsigned seed, const Deployment& deployment,
                      const std::function<void(Engine&, const World&, int)>& check) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-0.6, 0.6), z(0.75, 1.0), yaw(-180, 180), size(0.04, 0.3);
  std::uniform_int_distribution<int> action(0, 11);
  World w;
  Engine engine(deployment, realPlugins());
  auto addObject = [&](const std::string& id) {
    ObjectSpec o = box(id, {size(rng), size(rng), size(rng)}, {xy(rng), xy(rng), z(rng)});
    if (id == "TABLE") o = box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false);
    if (id.back() == '1') o.shape = sdk::CylinderShape{0.04, 0.12};
    w.objects[id] = o;
    engine.addObject(o);
  };
  for (auto a : {human("ACHILE", {0.9, 0, 0}, 180), robot("JIDO", {-0.9, 0, 0})}) {
    w.agents[a.id] = a;
    engine.addAgent(a);
  }
  addObject("TABLE");
  for (int i = 0; i < 8; ++i) addObject("O" + std::to_string(i));
  int next_id = 8;
  for (int step = 0; step < 40; ++step) {
    std::vector<std::string> movable;
    for (const auto& [id, o] : w.objects)
      if (o.movable) movable.push_back(id);
    const int a = action(rng);
    if (a < 5 && !movable.empty()) {  // move one object, snapping to surfaces sometimes
      const std::string id = movable[rng() % movable.size()];
      Pose p = sdk::testing::poseAt({xy(rng), xy(rng), z(rng)}, {0, 0, yaw(rng)});
      w.objects[id].pose = p;
      engine.move(id, p);
    } else if (a < 6) {  // move several
      for (std::size_t k = 0; k < movable.size(); k += 2) {
        Pose p = sdk::testing::poseAt({xy(rng), xy(rng), z(rng)});
        w.objects[movable[k]].pose = p;
        engine.move(movable[k], p);
      }
    } else if (a < 7 && movable.size() > 2) {  // remove one
      const std::string id = movable[rng() % movable.size()];
      w.objects.erase(id);
      engine.remove(id);
    } else if (a < 8) {  // a new one
      addObject("N" + std::to_string(next_id++));
    } else if (a == 10) {  // Achile looks somewhere, or straight ahead again
      std::optional<Vec3> target;
      if (rng() % 3) target = Vec3{xy(rng), xy(rng), z(rng)};
      w.agents["ACHILE"].state.gaze_target = target;
      engine.setGaze("ACHILE", target);
    } else if (a == 11) {  // Achile points at something, or stops
      std::optional<sdk::Pointing> pointing;
      if (rng() % 3) pointing = sdk::Pointing{rng() % 2 ? "left" : "right", {xy(rng), xy(rng), z(rng)}};
      w.agents["ACHILE"].state.pointing = pointing;
      engine.setPointing("ACHILE", pointing);
    } else {  // an agent walks
      const std::string id = (a == 8) ? "ACHILE" : "JIDO";
      Pose p = sdk::testing::poseAt({xy(rng) * 2, xy(rng) * 2, 0}, {0, 0, yaw(rng)});
      w.agents[id].pose = p;
      engine.move(id, p);
    }
    engine.step(step + 1.0);
    check(engine, w, step);
  }
}

std::vector<unsigned> seeds() {
#ifdef VANTAGE_SANITIZED_BUILD
  // Sanitizers slow evaluation tenfold; one sequence is enough to expose memory errors.
  return {1u};
#else
  return {1u, 2u, 3u};
#endif
}
}  // namespace

TEST_CASE("incremental evaluation equals recomputation after every step of random perception", "[incremental]") {
  for (const unsigned seed : seeds())
    randomPerception(seed, sharedBeliefs(), [&](Engine& engine, const World& w, int step) {
      INFO("seed " << seed << ", step " << step);
      REQUIRE(engine.incrementalDiscrepancies().empty());
      REQUIRE(allFacts(engine) == fromScratch(w));
    });
}

TEST_CASE("with per-agent beliefs incremental evaluation equals recomputation on every belief", "[incremental][beliefs]") {
  // Achile looks around while objects move: his belief keeps what he saw last, and the
  // relations on it must state what a recomputation on that belief states.
  for (const unsigned seed : seeds()) {
    int diverging_steps = 0;
    randomPerception(seed, Deployment{}, [&](Engine& engine, const World&, int step) {
      INFO("seed " << seed << ", step " << step);
      REQUIRE(engine.perAgentBeliefs());
      REQUIRE(engine.incrementalDiscrepancies().empty());
      REQUIRE(engine.divergences("JIDO").empty());  // a robot believes what it perceives
      if (!engine.divergences("ACHILE").empty()) ++diverging_steps;
    });
    CHECK(diverging_steps > 5);  // the beliefs did part from the scene
  }
}

TEST_CASE("on several threads the engine states what it states on one, measurements included", "[incremental][threads]") {
  // sees, looksAt and pointsAt declare themselves concurrent: their pairs are spread over the
  // threads. More threads than cores interleave them as much as they can be.
  auto single = realPlugins(), several = realPlugins();
  single.threads = 1;
  several.threads = 4;
  Engine one({}, single), four({}, several);
  REQUIRE(one.threads() == 1);
  REQUIRE(four.threads() == 4);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> xy(-0.6, 0.6), z(0.75, 1.0), yaw(-180, 180), size(0.04, 0.3);
  std::vector<std::string> ids;
  for (Engine* e : {&one, &four}) {
    e->addAgent(human("ACHILE", {0.9, 0, 0}, 180));
    e->addAgent(human("BOB", {0, 0.9, 0}, -90));
    e->addAgent(robot("JIDO", {-0.9, 0, 0}));
    e->addObject(box("TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false));
  }
  for (int i = 0; i < 24; ++i) {
    const ObjectSpec o = box("O" + std::to_string(i), {size(rng), size(rng), size(rng)}, {xy(rng), xy(rng), z(rng)});
    ids.push_back(o.id);
    one.addObject(o);
    four.addObject(o);
  }
  auto render = [](const std::vector<sdk::Fact>& facts) {
    std::vector<std::string> out;
    for (const auto& f : facts) {
      std::ostringstream line;
      line << f.model << "|" << f.subject << " " << f.predicate << " " << f.object;
      for (const auto& [name, value] : f.measurement)
        if (const double* number = std::get_if<double>(&value)) line << " " << name << "=" << *number;
      out.push_back(line.str());
    }
    return out;
  };
  std::size_t visible = 0;
  for (int step = 0; step < 30; ++step) {
    const std::string& id = ids[rng() % ids.size()];
    const Pose p = sdk::testing::poseAt({xy(rng), xy(rng), z(rng)}, {0, 0, yaw(rng)});
    one.move(id, p);
    four.move(id, p);
    if (step % 5 == 4) {
      const Pose walk = sdk::testing::poseAt({xy(rng) * 2, 1.0 + xy(rng), 0}, {0, 0, -90 + yaw(rng) / 6});
      one.move("BOB", walk);
      four.move("BOB", walk);
    }
    one.step(step + 1.0);
    four.step(step + 1.0);
    INFO("step " << step);
    const auto a = render(vantage::Diagnostics(one).statedFacts()), b = render(vantage::Diagnostics(four).statedFacts());
    REQUIRE(a == b);
    visible += static_cast<std::size_t>(std::count_if(a.begin(), a.end(), [](const std::string& f) {
      return f.find("isVisible true") != std::string::npos;
    }));
  }
  CHECK(visible > 30);  // the agents did see things
  CHECK(render(vantage::Diagnostics(one).recomputeAll(vantage::Diagnostics::Recompute::Culled)) == render(vantage::Diagnostics(four).recomputeAll(vantage::Diagnostics::Recompute::Culled)));
}

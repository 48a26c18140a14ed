// The reachability search against answers known by construction (reach_truth), and the
// tabletop cases a single IK shot got wrong.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <map>
#include <random>
#include <iostream>
#include <thread>

#include "queries/geometry.hpp"
#include "support/reach_areas.hpp"
#include "support/reach_truth.hpp"

using namespace vantage;
using namespace vantage::core;

namespace {
const std::string kPanda = std::string(VANTAGE_EXAMPLES_DIR) + "/robots/panda/panda_arm.urdf";

void addBox(Scene& scene, const std::string& id, const Vec3& size, const Vec3& centre, bool movable = true) {
  scene.add(reach_truth::box(id, size, centre, movable));
}

void addPanda(Scene& scene, const Vec3& base) { scene.add(reach_truth::panda("PANDA", RobotModel::load(kPanda), base)); }

// The Panda with its base at 0.75 m, and a table ahead whose top is level with the base.
void addPandaAtTable(Scene& scene) {
  addPanda(scene, {0, 0, 0.75});
  addBox(scene, "TABLE", {1.0, 1.2, 0.05}, {0.6, 0, 0.725}, false);
}

sdk::Reach ask(Geometry& geometry, const std::string& agent, const std::string& target) {
  geometry.sync();
  const auto r = geometry.reach(agent, target, 0.05);
  UNSCOPED_INFO(target << ": " << sdk::toString(r.status) << " after " << r.solves << " solves, depth " << r.depth
                       << ", distance " << r.distance << ", blockers " << ::Catch::Detail::stringify(r.blockers));
  return r;
}
}  // namespace

TEST_CASE("ground truth: free postures are found, sealed targets are false+, far ones false-", "[reach][truth]") {
  reach_truth::Options options;
  options.panda_urdf = kPanda;
  options.seed = 20111;
#ifdef VANTAGE_REACH_TRUTH_CASES
  options.cases = VANTAGE_REACH_TRUTH_CASES;
#else
  options.cases = 12;
#endif
  int free_cases = 0, free_true = 0;
  for (const auto& family : reach_truth::standardFamilies()) {
    const auto generation_started = std::chrono::steady_clock::now();
    const auto outcomes = reach_truth::run(family, options);
    double query_seconds = 0;
    std::map<int, std::vector<double>> by;
    for (const auto& o : outcomes) query_seconds += o.seconds, by[static_cast<int>(o.expected)].push_back(o.seconds * 1e3);
    for (auto& [k, v] : by) { std::sort(v.begin(), v.end()); std::cout << " median[" << k << "]=" << v[v.size()/2] << "ms max=" << v.back(); }
    std::cout << "  (" << std::chrono::duration<double>(std::chrono::steady_clock::now() - generation_started).count()
              << " s in all, " << query_seconds << " s answering)\n";
    const auto s = reach_truth::summarize(outcomes);
    std::cout << family.name << ": " << s.free_true << "/" << s.free_cases << " free cases true, " << s.sealed_false_plus
              << "/" << s.sealed_cases << " sealed false+, " << s.far_false_minus << "/" << s.far_cases << " far false-\n";
    INFO(family.name);
    for (const auto& o : outcomes) {
      if (o.expected == reach_truth::Expected::Reachable && o.answer.status != sdk::Reach::Status::Reachable) {
        std::cout << "  missed: " << sdk::toString(o.answer.status) << " after " << o.answer.solves
                  << " solves, distance " << o.answer.distance << ", blockers";
        for (const auto& b : o.answer.blockers) std::cout << " " << b;
        std::cout << "\n";
      }
    }
    CHECK(s.sealed_true == 0);                        // never true through a closed box
    CHECK(s.sealed_false_plus == s.sealed_cases);     // in reach, but only through the walls
    CHECK(s.far_false_minus == s.far_cases);
    CHECK(s.free_cases >= options.cases - 1);         // the generator found postures
    free_cases += s.free_cases;
    free_true += s.free_true;
  }
  std::cout << "recall of true: " << free_true << "/" << free_cases << " = " << 100.0 * free_true / free_cases << "%\n";
  CHECK(free_true >= 0.98 * free_cases);
}

TEST_CASE("a person sitting at a table reaches a box standing in front of them on it", "[reach]") {
  Scene scene;
  Geometry geometry(scene);
  scene.add(reach_truth::human("HUMAN", 1.75, true));
  addBox(scene, "TABLE", {0.8, 1.2, 0.04}, {0.55, 0, 0.70}, false);  // top at 0.72, near edge 0.15 m ahead
  addBox(scene, "BOX", {0.1, 0.1, 0.1}, {0.45, -0.1, 0.77});
  const auto r = ask(geometry, "HUMAN", "BOX");
  CHECK(std::string(sdk::toString(r.status)) == "true");
  CHECK(r.blockers.empty());
  // The posture is part of the answer: the arm's joints, and the hand within τ of the box.
  REQUIRE(r.joints.size() == r.posture.size());
  CHECK(r.joints.size() == 9);
  CHECK((r.end_effector_pose.translation() - Vec3(0.45, -0.1, 0.77)).norm() <= 0.05 + 1e-9);
}

TEST_CASE("the Panda reaches a small box resting on another box, and a flat object on the table, from above",
          "[reach]") {
  Scene scene;
  Geometry geometry(scene);
  addPandaAtTable(scene);
  addBox(scene, "LOWER", {0.2, 0.2, 0.15}, {0.5, 0.1, 0.825});
  addBox(scene, "UPPER", {0.05, 0.05, 0.05}, {0.5, 0.1, 0.925});
  addBox(scene, "BOOK", {0.2, 0.15, 0.02}, {0.45, -0.25, 0.76});
  for (const std::string target : {"UPPER", "BOOK"}) {
    INFO(target);
    const auto r = ask(geometry, "PANDA", target);
    CHECK(std::string(sdk::toString(r.status)) == "true");
    // The posture returned is the one that was checked: collision-free, at the target.
    Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(r.posture.data(), static_cast<Eigen::Index>(r.posture.size()));
    const auto& chain = geometry.chainsOf(scene.entity("PANDA")).at(0);
    CHECK(geometry.collisions(scene.entity("PANDA"), chain, q, target).empty());
    CHECK((forward(chain, scene.entity("PANDA").pose, q).tip.translation() - scene.box(target).center()).norm() <=
          0.05 + 1e-9);
  }
}

TEST_CASE("false+ reports the least-penetrating posture: its blockers, its depth and the posture", "[reach]") {
  Scene scene;
  Geometry geometry(scene);
  addPandaAtTable(scene);
  addBox(scene, "BALL", {0.04, 0.04, 0.04}, {0.5, 0, 0.95});
  addBox(scene, "CRATE", {0.34, 0.34, 0.34}, {0.5, 0, 0.95});  // solid, around the target
  const auto r = ask(geometry, "PANDA", "BALL");
  CHECK(std::string(sdk::toString(r.status)) == "false+");
  CHECK(r.blockers == std::vector<std::string>{"CRATE"});
  CHECK(r.depth > 0.0);
  CHECK(r.posture.size() == 7);
  CHECK(r.solves == 32);  // the whole budget: false+ only when it ran out
  // A smaller budget gives up sooner, with the same answer.
  sdk::ReachOptions small;
  small.max_solves = 3;
  const auto quick = geometry.reach("PANDA", "BALL", small);
  CHECK(quick.solves == 3 + 1);  // the budget, and the last answer's posture tried on top of it
  CHECK(std::string(sdk::toString(quick.status)) == "false+");
}

TEST_CASE("false- stays cheap: no solver run when the target is beyond the arm's length", "[reach]") {
  Scene scene;
  Geometry geometry(scene);
  addPanda(scene, {0, 0, 0.75});
  addBox(scene, "FAR", {0.04, 0.04, 0.04}, {2.0, 0, 0.9});
  const auto before = geometry.ikSolves();
  const auto r = ask(geometry, "PANDA", "FAR");
  CHECK(std::string(sdk::toString(r.status)) == "false-");
  CHECK_FALSE(r.solved);
  CHECK(geometry.ikSolves() == before);
  CHECK(r.posture.empty());
}

TEST_CASE("a warm start: asked again, the previous answer's posture is the first seed", "[reach]") {
  Scene scene;
  Geometry geometry(scene);
  addPandaAtTable(scene);
  addBox(scene, "CUP", {0.06, 0.06, 0.1}, {0.45, 0.3, 0.80});
  const auto first = ask(geometry, "PANDA", "CUP");
  REQUIRE(std::string(sdk::toString(first.status)) == "true");
  const auto second = ask(geometry, "PANDA", "CUP");
  CHECK(second.solves == 1);
  CHECK(second.posture == first.posture);  // already there: the solver stops at once
}

TEST_CASE("the search runs from several threads at once with the answers of one", "[reach][threads]") {
  Scene scene;
  Geometry geometry(scene);
  addPandaAtTable(scene);
  std::vector<std::string> targets;
  for (int i = 0; i < 12; ++i) {
    targets.push_back("T" + std::to_string(i));
    addBox(scene, targets.back(), {0.04, 0.04, 0.04}, {0.3 + 0.05 * i, -0.4 + 0.07 * i, 0.78 + 0.03 * (i % 4)});
  }
  geometry.sync();
  Geometry serial_geometry(scene);
  serial_geometry.sync();
  std::vector<sdk::Reach> serial, parallel(targets.size());
  for (const auto& t : targets) serial.push_back(serial_geometry.reach("PANDA", t, 0.05));
  std::vector<std::thread> threads;
  for (int w = 0; w < 2; ++w)
    threads.emplace_back([&, w] {
      for (std::size_t i = static_cast<std::size_t>(w); i < targets.size(); i += 2)
        parallel[i] = geometry.reach("PANDA", targets[i], 0.05);
    });
  for (auto& t : threads) t.join();
  for (std::size_t i = 0; i < targets.size(); ++i) {
    INFO(targets[i]);
    CHECK(parallel[i].status == serial[i].status);
    CHECK(parallel[i].posture == serial[i].posture);
  }
}

TEST_CASE("paper figure 5.2: the box under the orange box is false+ for the Panda whatever the budget", "[reach][paper]") {
  // The geometry of examples/paper_fig5.yaml at 5.2. The Panda has no hand: its flange must
  // come within 5 cm of the grey box's centre, and the orange box sits on top. With ten
  // times the budget no free posture turns up; without the orange box one does at once.
  Scene scene;
  Geometry geometry(scene);
  addPanda(scene, {-0.7, -0.3, 0.75});
  addBox(scene, "PEDESTAL", {0.3, 0.3, 0.75}, {-0.7, -0.3, 0.375}, false);
  addBox(scene, "TABLE", {1.2, 0.8, 0.05}, {0, 0, 0.725}, false);
  addBox(scene, "GREY_BOX", {0.1, 0.1, 0.1}, {0, -0.06, 0.8});
  addBox(scene, "ORANGE_BOX", {0.06, 0.06, 0.06}, {0, -0.06, 0.88});
  geometry.sync();
  sdk::ReachOptions generous;
  generous.max_solves = 320;
  const auto r = geometry.reach("PANDA", "GREY_BOX", generous);
  CHECK(std::string(sdk::toString(r.status)) == "false+");
  CHECK(r.solves == 320);
  CHECK(std::find(r.blockers.begin(), r.blockers.end(), "ORANGE_BOX") != r.blockers.end());
  scene.remove("ORANGE_BOX");
  CHECK(std::string(sdk::toString(ask(geometry, "PANDA", "GREY_BOX").status)) == "true");
}

TEST_CASE("context never changes an answer: entities outside the workspace, names and insertion order", "[reach][context]") {
  // A standing person (1.75 m) and a box 40 cm in front of her at waist height, in free space;
  // then the same person and box in 20 rooms: a Panda 1.6 m in front of her with a shelf
  // behind it, boxes scattered beyond her reach, every id random, added in a random order.
  std::mt19937 rng(1729);
  auto name = [&](const char* prefix) {
    std::string s = prefix;
    for (int i = 0; i < 6; ++i) s += static_cast<char>('A' + rng() % 26);
    return s;
  };
  Vec3 at(0.4, -0.1, 1.0);
  auto answer = [&](bool context) {
    Scene scene;
    Geometry geometry(scene);
    const std::string person = context ? name("P") : "HUMAN", target = context ? name("T") : "TARGET";
    std::vector<Entity> entities{reach_truth::human(person, 1.75, false),
                                 reach_truth::box(target, {0.05, 0.05, 0.05}, at)};
    if (context) {
      Entity robot = reach_truth::panda(name("R"), RobotModel::load(kPanda), {1.6, 0, 0.0});
      robot.pose.linear() = Eigen::AngleAxisd(M_PI, Vec3::UnitZ()).toRotationMatrix();
      entities.push_back(std::move(robot));
      entities.push_back(reach_truth::box(name("S"), {0.4, 1.2, 1.8}, {2.1, 0, 0.9}, false));
      std::uniform_real_distribution<double> angle(0, 2 * M_PI), radius(2.2, 4.0), size(0.05, 0.6);
      for (int i = 0; i < 6; ++i) {
        const double a = angle(rng), r = radius(rng), s = size(rng);
        entities.push_back(reach_truth::box(name("B"), {s, s, s}, {r * std::cos(a), r * std::sin(a), s / 2}, rng() % 2));
      }
      std::shuffle(entities.begin(), entities.end(), rng);
    }
    for (auto& e : entities) scene.add(std::move(e));
    geometry.sync();
    const auto r = geometry.reach(person, target, 0.05);
    UNSCOPED_INFO((context ? "room" : "free space") << ": " << sdk::toString(r.status) << " after " << r.solves
                                                    << " solves, blockers " << ::Catch::Detail::stringify(r.blockers));
    return std::string(sdk::toString(r.status));
  };
  const std::string alone = answer(false);
  CHECK(alone == "true");  // 40 cm in front at waist height: within anyone's reach
  for (int room = 0; room < 20; ++room) {
    INFO("room " << room);
    CHECK(answer(true) == alone);
  }
  // A grid of 18 targets 25-45 cm in front of her, across her shoulders, at two heights: each
  // the same answer in free space and in two rooms.
  for (double x : {0.25, 0.35, 0.45})
    for (double y : {-0.15, 0.0, 0.15})
      for (double z : {0.95, 1.25}) {
        at = Vec3(x, y, z);
        INFO("target at " << x << ", " << y << ", " << z);
        const std::string free = answer(false);
        CHECK(free == "true");
        for (int room = 0; room < 2; ++room) CHECK(answer(true) == free);
      }
}

TEST_CASE("a perceived body that overlaps the furniture a little is not blocked by that overlap", "[reach][context]") {
  // Sitting at a table whose near edge the perceived torso (front at 9.6 cm) overlaps by 1.5 cm:
  // a mug 25 cm in front of her on the table.
  for (const double overlap : {0.0, 0.015, 0.025}) {
    INFO("the torso " << overlap * 100 << " cm into the table");
    Scene scene;
    Geometry geometry(scene);
    scene.add(reach_truth::human("HUMAN", 1.75, true));
    const double edge = 0.11 * 1.75 / 2 - overlap;
    addBox(scene, "TABLE", {0.8, 1.2, 0.04}, {edge + 0.4, 0, 0.70}, false);
    addBox(scene, "MUG", {0.08, 0.08, 0.1}, {0.35, -0.1, 0.77});
    const auto r = ask(geometry, "HUMAN", "MUG");
    CHECK(std::string(sdk::toString(r.status)) == "true");
    if (overlap > 0) {
      REQUIRE(r.start_overlaps.size() == 1);
      CHECK(r.start_overlaps[0].entity == "TABLE");
      CHECK(r.start_overlaps[0].depth == Approx(overlap).margin(0.005));
    } else {
      CHECK(r.start_overlaps.empty());
    }
  }
  // Beyond the tolerance (3 cm) the answer says why: the agent is inside the table.
  Scene scene;
  Geometry geometry(scene);
  scene.add(reach_truth::human("HUMAN", 1.75, true));
  addBox(scene, "TABLE", {0.8, 1.2, 0.04}, {0.11 * 1.75 / 2 - 0.08 + 0.4, 0, 0.70}, false);
  addBox(scene, "MUG", {0.08, 0.08, 0.1}, {0.35, -0.1, 0.77});
  const auto r = ask(geometry, "HUMAN", "MUG");
  CHECK(std::string(sdk::toString(r.status)) == "false+");
  CHECK(r.reason == "agent inside TABLE");
  CHECK(r.blockers == std::vector<std::string>{"TABLE"});
}

namespace {
std::string describe(const reach_areas::Outcome& o) {
  std::ostringstream s;
  s << o.family << " " << o.height << " m" << (o.family == "sitting" ? ", table " + std::to_string(o.gap) + " m away" : "")
    << ", " << reach_areas::toString(o.area) << " area, target " << o.target.transpose() << " ("
    << reach_areas::toString(o.context) << "): " << sdk::toString(o.answer.status) << " after " << o.answer.solves
    << " solves, blockers " << ::Catch::Detail::stringify(o.answer.blockers) << " depth " << o.answer.depth;
  return s.str();
}

// The first answer for a person and target (asked alone) is the one every other context must give.
void checkSameAsAlone(std::map<std::string, std::string>& alone, const reach_areas::Outcome& o) {
  std::ostringstream key;
  key << o.height << " " << o.gap << " " << o.target.transpose();
  auto [it, first] = alone.emplace(key.str(), sdk::toString(o.answer.status));
  if (!first && it->second != sdk::toString(o.answer.status)) UNSCOPED_INFO("differs from alone: " << describe(o));
  CHECK(it->second == sdk::toString(o.answer.status));
}
}  // namespace

TEST_CASE("anthropometry: a standing person reaches the normal working area in front of her, alone or in a room",
          "[reach][anthropometry]") {
  reach_areas::Options options;  // 1.55 to 1.95 m
  options.panda_urdf = kPanda;
  std::map<std::string, std::string> alone;  // the answer per person and target, alone
  for (const auto context : {reach_areas::Context::Alone, reach_areas::Context::Furnished}) {
    const auto outcomes = reach_areas::standing(options, context);
    const auto t = reach_areas::tally(outcomes, reach_areas::Area::Normal);
    std::cout << "standing, " << reach_areas::toString(context) << ": " << t.reachable << "/" << t.cases << " true\n";
    CHECK(t.cases == 5 * 100);
    for (const auto& o : outcomes) {
      if (o.answer.status != sdk::Reach::Status::Reachable) UNSCOPED_INFO(describe(o));
      checkSameAsAlone(alone, o);
    }
    CHECK(t.reachable >= 0.995 * t.cases);
  }
}

TEST_CASE("anthropometry: seated at a table, the normal and maximum areas are reached, nothing beyond them",
          "[reach][anthropometry]") {
  reach_areas::Options options;  // 1.55 to 1.95 m, the torso 5 to 20 cm from the table, targets every 5 cm
  options.panda_urdf = kPanda;
  std::map<std::string, std::string> alone;  // the answer per person, table and target, alone
  for (const auto context : {reach_areas::Context::Alone, reach_areas::Context::Furnished}) {
    const auto outcomes = reach_areas::sitting(options, context);
    const auto normal = reach_areas::tally(outcomes, reach_areas::Area::Normal);
    const auto maximum = reach_areas::tally(outcomes, reach_areas::Area::Maximum);
    const auto beyond = reach_areas::tally(outcomes, reach_areas::Area::Beyond);
    std::cout << "sitting, " << reach_areas::toString(context) << ": normal " << normal.reachable << "/" << normal.cases
              << ", maximum " << maximum.reachable << "/" << maximum.cases << " (false+ " << maximum.false_plus
              << "), beyond " << beyond.reachable << "/" << beyond.cases << " true\n";
    for (const auto& o : outcomes) {
      const bool reached = o.answer.status == sdk::Reach::Status::Reachable;
      if (reached == (o.area == reach_areas::Area::Beyond)) UNSCOPED_INFO(describe(o));
      checkSameAsAlone(alone, o);
    }
    CHECK(normal.cases >= 500);
    CHECK(maximum.cases >= 1000);
    CHECK(beyond.cases >= 1000);
    CHECK(normal.reachable >= 0.995 * normal.cases);
    CHECK(maximum.reachable >= 0.98 * maximum.cases);
    CHECK(beyond.reachable == 0);  // not from the seat
  }
}

TEST_CASE("a person's own body: contacts anatomy allows, and an arm through the body", "[reach][anatomy]") {
  // The left arm of a standing 1.75 m person, elbow bent 90 degrees forward; joints: trunk yaw
  // and lean, shoulder flexion, abduction (negative: inwards), rotation, elbow, wrist x3.
  auto blockers = [](ReachSearch::PersonModel model, double abduction_deg, bool sitting = false) {
    Scene scene;
    Geometry geometry(scene);
    geometry.setPersonModel(model);
    scene.add(reach_truth::human("HUMAN", 1.75, sitting));
    geometry.sync();
    const Entity& person = scene.entity("HUMAN");
    const KinematicChain& left = geometry.chainsOf(person).at(0);
    REQUIRE(left.end_effector == "left_hand");
    Eigen::VectorXd q = Eigen::VectorXd::Zero(9);
    q[3] = abduction_deg * M_PI / 180;
    q[5] = M_PI / 2;
    return geometry.collisions(person, left, q, "");
  };
  const auto anatomy = ReachSearch::PersonModel::Anatomy, rest = ReachSearch::PersonModel::RestContacts;
  CHECK(blockers(anatomy, 0).empty());  // at the side, clear of the waist
  // Drawn in by 10 degrees, the upper arm presses on the waist by less than its radius: a
  // contact the body allows, and a collision where no contact is allowed.
  CHECK(blockers(anatomy, -10).empty());
  CHECK(blockers(rest, -10) == std::vector<std::string>{"HUMAN"});
  // Drawn in by 30 degrees, the arm passes through the waist.
  CHECK(blockers(anatomy, -30) == std::vector<std::string>{"HUMAN"});
}

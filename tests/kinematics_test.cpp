// The inverse kinematics solver on the Panda and on the human arm model.
#include <catch2/catch.hpp>

#include <iostream>
#include <random>

#include "world/kinematics.hpp"

using namespace vantage;
using namespace vantage::core;

namespace {
const std::string kPanda = std::string(VANTAGE_EXAMPLES_DIR) + "/robots/panda/panda_arm.urdf";

// Solves from fixed seeds: the comfortable posture, then random ones within the limits.
IkSolution solve(const KinematicChain& chain, const Vec3& target, double tolerance, int seeds) {
  std::vector<Eigen::VectorXd> starts{comfortPosture(chain)};
  std::mt19937 rng(20110731);
  while (static_cast<int>(starts.size()) < seeds) starts.push_back(randomPosture(chain, rng));
  IkSolution best;
  best.error = std::numeric_limits<double>::infinity();
  for (const auto& seed : starts) {
    IkSolution s = solveIk(chain, Pose::Identity(), target, tolerance, seed);
    if (s.error < best.error) best = s;
    if (best.error <= tolerance) break;
  }
  return best;
}

bool withinLimits(const KinematicChain& chain, const Eigen::VectorXd& q) {
  for (std::size_t i = 0; i < chain.joints.size(); ++i)
    if (q[static_cast<Eigen::Index>(i)] < chain.joints[i].lower - 1e-12 ||
        q[static_cast<Eigen::Index>(i)] > chain.joints[i].upper + 1e-12)
      return false;
  return true;
}
}  // namespace

TEST_CASE("Panda: targets from forward kinematics of random configurations are reached within limits", "[ik]") {
  const auto model = RobotModel::load(kPanda);
  const KinematicChain chain = robotChain(*model, "panda_link8");
  REQUIRE(chain.joints.size() == 7);
  std::mt19937 rng(42);
  const int trials = 200;
  int reached = 0;
  for (int t = 0; t < trials; ++t) {
    Eigen::VectorXd q(7);
    for (std::size_t i = 0; i < 7; ++i)
      q[static_cast<Eigen::Index>(i)] =
          std::uniform_real_distribution<double>(chain.joints[i].lower, chain.joints[i].upper)(rng);
    const Vec3 target = forward(chain, Pose::Identity(), q).tip.translation();
    const IkSolution s = solve(chain, target, 0.01, 8);
    REQUIRE(withinLimits(chain, s.q));
    if (s.error <= 0.01) ++reached;
  }
  std::cout << "Panda IK: " << reached << " of " << trials << " random reachable targets within 1 cm ("
            << 100.0 * reached / trials << "%)\n";
  CHECK(reached >= 0.95 * trials);
}

TEST_CASE("the solver is deterministic", "[ik]") {
  const auto model = RobotModel::load(kPanda);
  const KinematicChain chain = robotChain(*model, "panda_link8");
  const Vec3 target(0.4, 0.2, 0.5);
  const IkSolution a = solve(chain, target, 0.01, 8), b = solve(chain, target, 0.01, 8);
  CHECK(a.q == b.q);
  CHECK(a.error == b.error);
}

TEST_CASE("human arms reach around the body within human joint limits", "[ik]") {
  for (const double height : {1.5, 1.75, 1.95}) {
    for (const auto posture : {sdk::Posture::Standing, sdk::Posture::Sitting}) {
      sdk::AgentState state;
      state.height = height;
      state.posture = posture;
      const auto arms = humanArms(state);
      REQUIRE(arms.size() == 2);
      const double shoulder = posture == sdk::Posture::Standing ? 0.818 * height : 0.573 * height;
      INFO("height " << height << (posture == sdk::Posture::Sitting ? " sitting" : " standing"));
      // In front at chest height, half an arm away: both hands.
      for (const auto& arm : arms) {
        const IkSolution s = solve(arm, Vec3(0.3 * height, 0, shoulder - 0.1 * height), 0.05, 4);
        CHECK(s.error <= 0.05);
        CHECK(withinLimits(arm, s.q));
      }
      // Two arm's lengths ahead: out of reach, and the bound says so.
      const Vec3 far(1.2 * height, 0, shoulder);
      CHECK((far - arms[0].root.translation()).norm() > arms[0].reach);
    }
  }
}

#include "queries/geometry.hpp"

TEST_CASE("collision checks: the environment but the target, and non-adjacent links of the arm", "[ik][collision]") {
  Scene scene;
  Geometry geometry(scene);
  Entity robot;
  robot.id = "JIDO";
  robot.kind = EntityKind::Robot;
  AgentSpec spec;
  spec.id = "JIDO";
  spec.kind = EntityKind::Robot;
  spec.urdf = kPanda;
  spec.end_effectors = {"panda_link8"};
  robot.agent_spec = spec;
  robot.robot = RobotModel::load(kPanda);
  scene.add(robot);
  const KinematicChain& chain = geometry.chainsOf(scene.entity("JIDO")).at(0);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q[3] = -0.5;
  CHECK(geometry.collisions(scene.entity("JIDO"), chain, q, "").empty());  // upright, nothing around
  // Links 5 and 7 touch as drawn: a rest contact, not a self-collision.
  CHECK(std::isinf(chain.allowedContact("panda_link5", "panda_link7")));
  CHECK(std::isinf(chain.allowedContact("panda_link7", "panda_link5")));
  // Folded at the elbow and turned back on itself: the wrist (link 7) meets link 2.
  Eigen::VectorXd folded(7);
  folded << -0.831341, 0.891231, 2.20972, -3.03677, -0.0109572, 0.260696, 1.66277;
  CHECK(geometry.collisions(scene.entity("JIDO"), chain, folded, "") == std::vector<std::string>{"JIDO"});
  // A box around the elbow blocks; the same box as the target does not.
  Entity box;
  box.id = "BOX";
  box.shape = sdk::BoxShape{Vec3(0.2, 0.2, 0.2)};
  box.pose.translation() = Vec3(0.05, 0, 0.65);
  scene.add(box);
  CHECK(geometry.collisions(scene.entity("JIDO"), chain, q, "") == std::vector<std::string>{"BOX"});
  CHECK(geometry.collisions(scene.entity("JIDO"), chain, q, "BOX").empty());
}

TEST_CASE("a joint without a value sits at 0, or at the nearest value within its limits", "[urdf]") {
  const auto model = RobotModel::load(kPanda);
  const auto& j4 = model->joints().at("panda_joint4");  // limits [-176, -4] degrees: 0 is outside
  CHECK(defaultJointValue(j4) == Approx(-0.0698 * 180 / M_PI));
  CHECK(defaultJointValue(model->joints().at("panda_joint1")) == 0.0);
  const auto unset = model->linkPoses(Pose::Identity(), {});
  const auto at_limit = model->linkPoses(Pose::Identity(), {{"panda_joint4", -0.0698 * 180 / M_PI}});
  CHECK(unset.at("panda_link8").isApprox(at_limit.at("panda_link8")));
  CHECK(jointValueProblem(*model, "panda_joint4", -90).empty());
  CHECK_THAT(jointValueProblem(*model, "panda_joint4", 0), Catch::Contains("outside the limits"));
  CHECK_THAT(jointValueProblem(*model, "panda_joint8", 0), Catch::Contains("fixed"));
}

#pragma once
// Kinematic chains (a robot's arm from its URDF, a human's arms with a leaning torso),
// forward kinematics, position Jacobians, and generalized inverse kinematics by damped least
// squares with joint limits and a null-space pull towards a comfortable posture.

#include <Eigen/Dense>

#include <memory>
#include <set>
#include <string>
#include <vector>

#include "bodies.hpp"

namespace vantage::core {

// Geometry that moves with one frame of a chain (for collision checks).
struct ChainGeometry {
  std::string link;
  std::shared_ptr<const Shape> shape;
  Pose offset = Pose::Identity();  // in the frame
};

struct KinematicChain {
  struct Joint {
    std::string name;
    Pose origin = Pose::Identity();  // from the previous frame (or the root) to this joint
    Vec3 axis = Vec3::UnitZ();
    bool prismatic = false;
    double lower = 0, upper = 0;  // radians or metres
    double comfort = 0;           // the posture the null-space term pulls towards
    std::vector<ChainGeometry> geometry;  // attached to the frame after this joint's motion
  };
  std::string end_effector;
  Pose root = Pose::Identity();  // in the agent's frame
  std::vector<Joint> joints;
  Pose tip = Pose::Identity();   // from the last frame to the end-effector point
  double reach = 0;              // no posture puts the tip farther than this from the root
  // Pairs of links whose geometry already touches in the rest posture (as their meshes are
  // drawn, the Panda's links 5 and 7 do): like a MoveIt setup's "default" pairs, never a
  // self-collision.
  std::set<std::pair<std::string, std::string>> touching_at_rest;
};

// Chains the solver takes: at most this many joints.
inline constexpr int kMaxChainJoints = 16;

struct ChainPosture {
  std::vector<Pose> frames;  // world frame after each joint's motion
  Pose tip;
};

ChainPosture forward(const KinematicChain& chain, const Pose& agent, const Eigen::VectorXd& q);
Eigen::MatrixXd positionJacobian(const KinematicChain& chain, const ChainPosture& posture);

struct IkSolution {
  Eigen::VectorXd q;
  double error = 0;  // distance from the tip to the target
  int iterations = 0;
};

// Drives the chain's tip to @p target from @p seed. Deterministic; every q within limits.
IkSolution solveIk(const KinematicChain& chain, const Pose& agent, const Vec3& target, double tolerance,
                   const Eigen::VectorXd& seed);

// Deterministic seeds: the comfortable posture, then spread-out postures within the limits.
std::vector<Eigen::VectorXd> ikSeeds(const KinematicChain& chain, int count);

// A human's two arms ("left_hand", "right_hand"): torso yaw and lean (2), shoulder (3),
// elbow (1), wrist (3: rotation, flexion, deviation), sized by height, with human joint limits.
std::vector<KinematicChain> humanArms(const sdk::AgentState& state);

// The chain of a robot from its URDF root to @p end_effector; its geometry is the URDF's
// collision geometry. Throws std::invalid_argument when the link is not in the model.
KinematicChain robotChain(const RobotModel& model, const std::string& end_effector);

}  // namespace vantage::core

#pragma once
// Kinematic chains (a robot's arm from its URDF, a human's arms with a leaning torso),
// forward kinematics, position Jacobians, and generalized inverse kinematics by damped least
// squares with joint limits and a null-space pull towards a comfortable posture.

#include <Eigen/Dense>

#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "world/bodies.hpp"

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
    double weight = 1;            // the cost of moving it: the solver moves it 1/weight as readily
    std::vector<ChainGeometry> geometry;  // attached to the frame after this joint's motion
  };
  std::string end_effector;
  Pose root = Pose::Identity();  // in the agent's frame
  std::vector<Joint> joints;
  Pose tip = Pose::Identity();   // from the last frame to the end-effector point
  double reach = 0;              // no posture puts the tip farther than this from the root
  Vec3 anchor = Vec3::Zero();    // in the agent's frame, where the arm starts (a person's shoulder): the nearest is tried first
  double anchor_reach = std::numeric_limits<double>::infinity();  // no posture puts the tip farther than this from the anchor
  // Spheres along the links' geometry, for the obstacle-avoidance term (see Avoidance): each
  // moves with frame `frame`, its centre given in that frame.
  struct Proxy {
    std::size_t frame = 0;
    Vec3 centre = Vec3::Zero();
    double radius = 0;
    std::string link;  // the link whose geometry it covers
  };
  std::vector<Proxy> proxies;
  // Contacts between parts of the agent's own body that are not a self-collision, up to a
  // depth (metres; infinity: any contact), keyed by the two parts' names in either order: two
  // links of the chain, or a link and one of `still_parts`. A robot's pairs are the links
  // that touch as drawn in its rest posture (a MoveIt setup's "default" pairs: the Panda's
  // links 5 and 7); a person's come from anatomy (humanArms): a limb may press into the
  // torso, the head or the legs until its bone would reach their surface.
  std::map<std::pair<std::string, std::string>, double> allowed_contact;
  // Parts of the agent's perceived body that stay where they are while the chain moves and
  // that its links must not pass through (a person's thighs, shins and feet).
  std::set<std::string> still_parts;
  // Whether the avoidance term keeps the chain's links off its own body too (a person keeps
  // the arm off the chest while reaching across it; a robot arm's reaching postures seldom
  // fold into themselves, and the distance to its link meshes costs more).
  bool avoids_itself = false;
  // Postures the search starts from after the comfortable one, before approaches and random
  // restarts: the ways a person holds the arm to reach over a table (elbow raised in front,
  // elbow out to the side, arm extended). Empty for robots.
  std::vector<Eigen::VectorXd> postures;
  // How far a link may press into furniture (`movable: false`) without it counting as a
  // collision: a person's flesh gives way where a forearm rests on a table's edge (a robot's
  // links: 0). An object pressed on would move: any contact with one counts.
  double soft_contact = 0;
  // How deep a contact between parts @p a and @p b may go (0 when no contact is allowed).
  double allowedContact(const std::string& a, const std::string& b) const;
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
  double error = 0;  // distance from the tip to the goal (0 inside a goal region)
  int iterations = 0;
};

// Where a solve drives the chain's tip: anywhere within @p radius of @p centre (0: the point).
struct IkGoal {
  Vec3 centre = Vec3::Zero();
  double radius = 0;
};

// The secondary task that keeps a chain's links off obstacles: for a posture's frames (world,
// after each joint's motion), where links come closer to an obstacle than a margin, the
// point of the link (moving with frame `frame`), the unit direction that takes it away and
// by how much (metres: the margin minus the signed distance, larger when penetrating).
class Avoidance {
 public:
  struct Push {
    std::size_t frame = 0;
    std::size_t first_joint = 0;  // the joints that may move the point away: first_joint..frame
    Vec3 point = Vec3::Zero();
    Vec3 direction = Vec3::UnitZ();
    double amount = 0;
  };
  virtual ~Avoidance() = default;
  // Fills @p out (cleared first) for @p frames, one per joint of the chain.
  virtual void pushes(const Pose* frames, std::size_t count, std::vector<Push>& out) const = 0;
};

// Drives the chain's tip to @p target from @p seed. Deterministic; every q within limits.
IkSolution solveIk(const KinematicChain& chain, const Pose& agent, const Vec3& target, double tolerance,
                   const Eigen::VectorXd& seed);

// Drives the chain's tip into @p goal from @p seed, stopping once inside it (well within the
// region, by a margin of its radius) and, with @p avoidance, once no link needs pushing
// either. Avoidance acts in the null space of the tip's task, so it never pulls the tip away
// from the goal. At most @p max_iterations steps. Deterministic; every q within limits.
// The null-space term pulls towards @p preferred (default: the chain's comfortable posture):
// a run from one of the chain's reaching postures keeps its character.
IkSolution solveIk(const KinematicChain& chain, const Pose& agent, const IkGoal& goal, const Eigen::VectorXd& seed,
                   const Avoidance* avoidance = nullptr, int max_iterations = 150,
                   const Eigen::VectorXd* preferred = nullptr);

// The posture the chain's comfort values give.
Eigen::VectorXd comfortPosture(const KinematicChain& chain);

// A posture drawn uniformly within the chain's joint limits (one draw per joint, root first).
template <class Rng>
Eigen::VectorXd randomPosture(const KinematicChain& chain, Rng& rng) {
  Eigen::VectorXd q(static_cast<Eigen::Index>(chain.joints.size()));
  for (std::size_t i = 0; i < chain.joints.size(); ++i)
    q[static_cast<Eigen::Index>(i)] = std::uniform_real_distribution<double>(chain.joints[i].lower, chain.joints[i].upper)(rng);
  return q;
}

// A human's two arms ("left_hand", "right_hand"): torso yaw and lean (2), shoulder (3),
// elbow (1), wrist (3: rotation, flexion, deviation), sized by height, with human joint limits.
std::vector<KinematicChain> humanArms(const sdk::AgentState& state);

// The chain of a robot from its URDF root to @p end_effector; its geometry is the URDF's
// collision geometry. Throws std::invalid_argument when the link is not in the model.
KinematicChain robotChain(const RobotModel& model, const std::string& end_effector);

}  // namespace vantage::core

#include "world/kinematics.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <tuple>

namespace vantage::core {
namespace {
constexpr double kDeg = M_PI / 180.0;
// The soft tissue over a forearm's bones where it rests on an edge: about a centimetre.
constexpr double kFleshDepth = 0.01;

Pose motion(const KinematicChain::Joint& j, double q) {
  Pose m = Pose::Identity();
  if (j.prismatic) m.translation() = q * j.axis;
  else m.linear() = Eigen::AngleAxisd(q, j.axis).toRotationMatrix();
  return m;
}

Pose at(const Vec3& t) {
  Pose p = Pose::Identity();
  p.translation() = t;
  return p;
}
}  // namespace

ChainPosture forward(const KinematicChain& chain, const Pose& agent, const Eigen::VectorXd& q) {
  ChainPosture out;
  out.frames.reserve(chain.joints.size());
  Pose frame = agent * chain.root;
  for (std::size_t i = 0; i < chain.joints.size(); ++i) {
    frame = frame * chain.joints[i].origin * motion(chain.joints[i], q[static_cast<Eigen::Index>(i)]);
    out.frames.push_back(frame);
  }
  out.tip = frame * chain.tip;
  return out;
}

Eigen::MatrixXd positionJacobian(const KinematicChain& chain, const ChainPosture& posture) {
  const auto n = static_cast<Eigen::Index>(chain.joints.size());
  Eigen::MatrixXd jacobian(3, n);
  const Vec3 tip = posture.tip.translation();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Pose& frame = posture.frames[static_cast<std::size_t>(i)];
    const Vec3 axis = frame.linear() * chain.joints[static_cast<std::size_t>(i)].axis;
    jacobian.col(i) = chain.joints[static_cast<std::size_t>(i)].prismatic ? axis
                                                                          : Vec3(axis.cross(tip - frame.translation()));
  }
  return jacobian;
}

namespace {
// The solver behind both goals: the tip is pulled towards the nearest point within
// @p pull_radius of @p centre, and the solve is done once the tip is within @p done_distance
// of it (and no link needs pushing away).
IkSolution solveTowards(const KinematicChain& chain, const Pose& agent, const Vec3& centre, double pull_radius,
                        double done_distance, double region_radius, const Eigen::VectorXd& seed,
                        const Avoidance* avoidance, int max_iterations, const Eigen::VectorXd* preferred) {
  // Fixed-capacity matrices: no allocation inside the iterations.
  using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxChainJoints, 1>;
  using Jacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxChainJoints>;
  using Pseudo = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxChainJoints, 3>;
  const auto n = static_cast<Eigen::Index>(chain.joints.size());
  if (n > kMaxChainJoints) throw std::invalid_argument("a chain of more than 16 joints");
  Vector lower(n), upper(n), comfort(n), inverse_weight(n), q(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& j = chain.joints[static_cast<std::size_t>(i)];
    lower[i] = j.lower;
    upper[i] = j.upper;
    comfort[i] = preferred ? (*preferred)[i] : j.comfort;
    inverse_weight[i] = j.upper > j.lower ? 1.0 / j.weight : 0.0;  // a joint held still takes no share of the motion
  }
  q = seed.cwiseMax(lower).cwiseMin(upper);
  IkSolution s;
  std::array<Pose, kMaxChainJoints> frames;
  std::vector<Avoidance::Push> pushes;
  Jacobian jac(3, n);
  auto tipAt = [&](const Vector& x) {
    Pose frame = agent * chain.root;
    for (Eigen::Index i = 0; i < n; ++i) {
      frame = frame * chain.joints[static_cast<std::size_t>(i)].origin * motion(chain.joints[static_cast<std::size_t>(i)], x[i]);
      frames[static_cast<std::size_t>(i)] = frame;
    }
    return Vec3((frame * chain.tip).translation());
  };
  auto column = [&](Eigen::Index i, const Vec3& point) {
    const Pose& frame = frames[static_cast<std::size_t>(i)];
    const auto& joint = chain.joints[static_cast<std::size_t>(i)];
    const Vec3 axis = frame.linear() * joint.axis;
    return joint.prismatic ? axis : Vec3(axis.cross(point - frame.translation()));
  };
  for (s.iterations = 0; s.iterations < max_iterations; ++s.iterations) {
    const Vec3 tip = tipAt(q);
    const Vec3 offset = tip - centre;
    const double distance = offset.norm();
    if (avoidance) avoidance->pushes(frames.data(), static_cast<std::size_t>(n), pushes);
    if (distance <= done_distance && pushes.empty()) break;
    const Vec3 error = distance > pull_radius ? Vec3(centre + offset * (pull_radius / distance) - tip) : Vec3::Zero();
    for (Eigen::Index i = 0; i < n; ++i) jac.col(i) = column(i, tip);
    // Damping grows near singularities (small manipulability), as in Nakamura & Hanafusa.
    // Weighted: a joint of weight w moves 1/w as readily (a person bends the torso less
    // readily than the arm).
    const Jacobian weighted = jac * inverse_weight.asDiagonal();
    const Eigen::Matrix3d jjt = weighted * jac.transpose();
    const double manipulability = std::sqrt(std::max(0.0, jjt.determinant()));
    const double lambda = manipulability < 1e-3 ? 0.1 : 0.02;
    const Eigen::Matrix3d inverse = (jjt + lambda * lambda * Eigen::Matrix3d::Identity()).inverse();
    const Pseudo pseudo = weighted.transpose() * inverse;
    // Limit the task step so that the linearization holds.
    const double error_norm = error.norm();
    const Vec3 step = error_norm > 0.1 ? Vec3(error * (0.1 / error_norm)) : error;
    Vector dq = pseudo * step;
    // Secondary tasks, in the null space of the first: links away from obstacles (the
    // gradient of the penetration, through each pushed point's Jacobian), and towards the
    // comfortable posture, weaker while anything needs pushing.
    Vector secondary = (pushes.empty() ? 0.1 : 0.02) * (comfort - q);
    for (const auto& push : pushes) {
      const Vec3 move = push.direction * (3.0 * push.amount);
      for (auto i = static_cast<Eigen::Index>(push.first_joint); i <= static_cast<Eigen::Index>(push.frame) && i < n; ++i)
        secondary[i] += column(i, push.point).dot(move);
    }
    // Inside the pull radius the goal constrains nothing (it is a region, not a point): the
    // secondary tasks move the tip too, within the region. Outside, they keep out of the
    // tip's way.
    if (distance <= pull_radius) dq += secondary;
    else dq += secondary - pseudo * (jac * secondary);
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > 0.2) dq *= 0.2 / largest;
    q = (q + dq).cwiseMax(lower).cwiseMin(upper);
  }
  s.error = std::max(0.0, (tipAt(q) - centre).norm() - region_radius);
  s.q = q;
  return s;
}
}  // namespace

IkSolution solveIk(const KinematicChain& chain, const Pose& agent, const Vec3& target, double tolerance,
                   const Eigen::VectorXd& seed) {
  // Converge well inside the tolerance.
  return solveTowards(chain, agent, target, 0.0, 0.1 * tolerance, 0.0, seed, nullptr, 150, nullptr);
}

IkSolution solveIk(const KinematicChain& chain, const Pose& agent, const IkGoal& goal, const Eigen::VectorXd& seed,
                   const Avoidance* avoidance, int max_iterations, const Eigen::VectorXd* preferred) {
  // Pulled to well inside the region, so that the null-space tasks have room to move it.
  return solveTowards(chain, agent, goal.centre, 0.6 * goal.radius, 0.8 * goal.radius, goal.radius, seed, avoidance,
                      max_iterations, preferred);
}

double KinematicChain::allowedContact(const std::string& a, const std::string& b) const {
  if (auto it = allowed_contact.find({a, b}); it != allowed_contact.end()) return it->second;
  if (auto it = allowed_contact.find({b, a}); it != allowed_contact.end()) return it->second;
  return 0.0;
}

Eigen::VectorXd comfortPosture(const KinematicChain& chain) {
  Eigen::VectorXd q(static_cast<Eigen::Index>(chain.joints.size()));
  for (std::size_t i = 0; i < chain.joints.size(); ++i) q[static_cast<Eigen::Index>(i)] = chain.joints[i].comfort;
  return q;
}

std::vector<KinematicChain> humanArms(const sdk::AgentState& state) {
  const HumanProportions p(state);
  const double h = p.height;
  std::vector<KinematicChain> arms;
  for (const int side : {1, -1}) {
    KinematicChain c;
    c.end_effector = side > 0 ? "left_hand" : "right_hand";
    c.root = at(Vec3(0, 0, p.seat));
    auto joint = [&](const std::string& name, const Pose& origin, const Vec3& axis, double lo, double hi, double comfort) {
      KinematicChain::Joint j;
      j.name = name;
      j.origin = origin;
      j.axis = axis;
      j.lower = lo * kDeg;
      j.upper = hi * kDeg;
      j.comfort = comfort * kDeg;
      c.joints.push_back(j);
    };
    auto cylinder = [](double r, double length) { return std::make_shared<const Shape>(sdk::CylinderShape{r, length}); };
    const std::string s = side > 0 ? "l_" : "r_";
    const double torso = p.shoulder - p.hip;
    // Standing, the trunk turns and leans forward (bends at the hips) when the arm falls
    // short. Seated at a table it stays upright and facing the table: the working areas of
    // Barnes and Farley (normal: the forearm swept from the elbow; maximum: the arm extended
    // from the shoulder) are the arm's alone, and what lies beyond them is not reached from the
    // seat.
    if (p.sitting) {
      joint("torso_yaw", Pose::Identity(), Vec3::UnitZ(), 0, 0, 0);
      joint("torso_lean", Pose::Identity(), Vec3::UnitY(), 0, 0, 0);
    } else {
      joint("torso_yaw", Pose::Identity(), Vec3::UnitZ(), -40, 40, 0);
      joint("torso_lean", Pose::Identity(), Vec3::UnitY(), -10, 50, 0);  // positive: leaning forward
    }
    // People reach with the arm first and bend or turn the torso when the arm falls short.
    c.joints[0].weight = c.joints[1].weight = 4.0;
    // The torso as the arm meets it: rounded at the sides (a cross-section of a box between two
    // cylinders, the torso's depth their diameter), the chest as wide as the perceived
    // body's torso (0.2 h), the waist below it narrower (0.17 h; chest and waist breadths in
    // Pheasant's tables), where a hanging elbow tucks in. A box's corners would stand 4 cm
    // out of a real chest, where the upper arm swings in front of it.
    const double depth = 0.11 * h, chest = 0.55 * torso, waist = torso - chest;
    auto& torso_geometry = c.joints.back().geometry;
    for (const auto& [width, length, centre] : {std::tuple{0.2 * h, chest, waist + 0.5 * chest},
                                                 std::tuple{0.17 * h, waist, 0.5 * waist}}) {
      const double flat = width - depth;  // between the two rounded sides
      torso_geometry.push_back({"torso", std::make_shared<const Shape>(sdk::BoxShape{Vec3(depth, flat, length)}),
                                at(Vec3(0, 0, centre))});
      for (const int edge : {1, -1})
        torso_geometry.push_back({"torso", cylinder(0.5 * depth, length), at(Vec3(0, edge * 0.5 * flat, centre))});
    }
    torso_geometry.push_back(
        {"head", std::make_shared<const Shape>(sdk::SphereShape{p.head_radius}), at(Vec3(0, 0, p.head_centre - p.hip))});
    // Shoulder: flexion (forward raise), abduction (sideways raise), rotation about the arm.
    joint(s + "shoulder_flexion", at(Vec3(0, side * p.half_shoulders, torso)), -Vec3::UnitY(), -50, 180, 30);
    joint(s + "shoulder_abduction", Pose::Identity(), side * Vec3::UnitX(), -30, 150, 10);
    joint(s + "shoulder_rotation", Pose::Identity(), Vec3::UnitZ(), -90, 90, 0);
    const double upper_arm_radius = 0.025 * h, forearm_radius = 0.02 * h;
    c.joints.back().geometry = {{s + "upper_arm", cylinder(upper_arm_radius, p.upper_arm), at(Vec3(0, 0, -0.5 * p.upper_arm))}};
    joint(s + "elbow", at(Vec3(0, 0, -p.upper_arm)), -Vec3::UnitY(), 0, 150, 70);
    c.joints.back().geometry = {{s + "forearm", cylinder(forearm_radius, p.forearm), at(Vec3(0, 0, -0.5 * p.forearm))}};
    // The body's own contacts (the table in plugins/reachable/README.md): the arm's flesh gives way where
    // it presses on the chest, the head or the legs, its bone does not. A limb may go into
    // those parts by up to its own radius (its bone, the cylinder's axis, stays outside);
    // deeper, the arm passes through the body. The upper arm and the forearm are neighbours at
    // the elbow, which folds them against each other within its limit. The other arm is not
    // an obstacle: it is not held where it was perceived, it moves with the torso and out of
    // the way. The hand is the end effector and closes around what it reaches.
    // The torso meets the thighs at the hip, where it leans (within its limits): never a
    // collision.
    const std::string other = side > 0 ? "r_" : "l_";
    for (const std::string& side_prefix : {s, other})
      for (const std::string part : {"thigh", "shin", "foot"})
        c.allowed_contact[{"torso", side_prefix + part}] = std::numeric_limits<double>::infinity();
    for (const auto& [limb, radius] : {std::pair{s + "upper_arm", upper_arm_radius}, std::pair{s + "forearm", forearm_radius}}) {
      for (const std::string part : {"torso", "head"}) c.allowed_contact[{part, limb}] = radius;
      for (const std::string& side_prefix : {s, other})
        for (const std::string part : {"thigh", "shin", "foot"}) {
          c.still_parts.insert(side_prefix + part);
          c.allowed_contact[{side_prefix + part, limb}] = radius;
        }
    }
    joint(s + "wrist_rotation", at(Vec3(0, 0, -p.forearm)), Vec3::UnitZ(), -80, 80, 0);  // pronation
    joint(s + "wrist_flexion", Pose::Identity(), -Vec3::UnitY(), -70, 70, 0);
    joint(s + "wrist_deviation", Pose::Identity(), Vec3::UnitX(), -30, 30, 0);
    // Where a hand grasps: the palm's centre, between the fingers' roots and the wrist. The hand
    // is the end effector, not an obstacle: it closes around what it reaches.
    // Trunk (yaw, lean), shoulder (flexion, abduction, rotation), elbow, wrist (rotation,
    // flexion, deviation), in degrees, the rotations mirrored for the other side: the elbow
    // raised out to the side with the forearm across in front of the body; the elbow raised in
    // front with the hand coming down; the elbow low and back with the forearm rising over a
    // table's edge close to the body.
    const double m = -side;
    for (const std::array<double, 9>& degrees : {std::array<double, 9>{0, 0, 45, 60, 75 * m, 115, 25 * m, 45, 0},
                                                 std::array<double, 9>{0, 0, 60, 15, 85 * m, 115, 5 * m, 20, 28 * m},
                                                 std::array<double, 9>{0, 0, -15, 15, 25 * m, 125, 0, 10, 0}}) {
      Eigen::VectorXd q(9);
      for (int i = 0; i < 9; ++i) q[i] = degrees[static_cast<std::size_t>(i)] * kDeg;
      c.postures.push_back(q);
    }
    c.avoids_itself = true;
    c.soft_contact = kFleshDepth;
    c.anchor = Vec3(0, side * p.half_shoulders, p.seat + torso);
    c.tip = at(Vec3(0, 0, -0.35 * p.hand));
    c.reach = std::hypot(torso, p.half_shoulders) + p.upper_arm + p.forearm + 0.35 * p.hand;
    if (p.sitting) c.anchor_reach = p.upper_arm + p.forearm + 0.35 * p.hand;  // the trunk stays: the arm alone
    arms.push_back(std::move(c));
  }
  return arms;
}

KinematicChain robotChain(const RobotModel& model, const std::string& end_effector) {
  if (!model.hasLink(end_effector))
    throw std::invalid_argument("end effector '" + end_effector + "' is not a link of " + model.file());
  // The joints from the root to the end effector, found by walking up from it.
  std::map<std::string, std::string> parent_joint;
  for (const auto& [name, j] : model.joints()) parent_joint[j.child] = name;
  std::vector<std::string> path;
  for (std::string link = end_effector; link != model.root();) {
    auto it = parent_joint.find(link);
    if (it == parent_joint.end()) throw std::invalid_argument("link '" + link + "' has no parent joint");
    path.push_back(it->second);
    link = model.joints().at(it->second).parent;
  }
  std::reverse(path.begin(), path.end());

  std::map<std::string, std::vector<const RobotModel::Geometry*>> geometry;
  for (const auto& g : model.collisions()) geometry[g.link].push_back(&g);

  KinematicChain c;
  c.end_effector = end_effector;
  Pose pending = Pose::Identity();  // fixed transforms since the last moving frame
  double reach = 0;
  for (const auto& name : path) {
    const auto& j = model.joints().at(name);
    reach += j.origin.translation().norm();
    if (j.type == RobotModel::Joint::Type::Fixed) {
      pending = pending * j.origin;
    } else {
      KinematicChain::Joint joint;
      joint.name = name;
      joint.origin = pending * j.origin;
      joint.axis = j.axis;
      joint.prismatic = j.type == RobotModel::Joint::Type::Prismatic;
      joint.lower = j.type == RobotModel::Joint::Type::Continuous ? -M_PI : j.lower;
      joint.upper = j.type == RobotModel::Joint::Type::Continuous ? M_PI : j.upper;
      if (joint.prismatic) reach += std::max(std::abs(joint.lower), std::abs(joint.upper));
      joint.comfort = (joint.lower <= 0 && joint.upper >= 0) ? 0.0 : 0.5 * (joint.lower + joint.upper);
      c.joints.push_back(joint);
      pending = Pose::Identity();
    }
    // The child link's geometry moves with the current frame; the end effector's own link
    // is not an obstacle (it is where the object is).
    if (j.child == end_effector || c.joints.empty()) continue;
    for (const auto* g : geometry[j.child]) c.joints.back().geometry.push_back({g->link, g->shape, pending * g->origin});
  }
  c.tip = pending;
  c.reach = reach;
  c.anchor = c.root.translation();
  return c;
}

}  // namespace vantage::core

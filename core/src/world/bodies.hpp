#pragma once
// Agents' bodies: a human model scaled by height, and robots from their URDF. Each body is a
// set of shaped parts in the world, plus the agent's viewpoints (eyes, attention, pointing).

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vantage/entities.hpp"
#include "vantage/mesh_import.hpp"
#include "vantage/sdk/scene_view.hpp"

namespace vantage::core {

struct BodyPart {
  std::string name;  // "head", "r_hand", a URDF link name...
  std::shared_ptr<const Shape> shape;  // shared: a robot's link meshes are not copied per pose
  Pose pose = Pose::Identity();        // world
  sdk::Aabb local_box;                 // of the shape, in its own frame
};

struct AgentBody {
  std::vector<BodyPart> parts;            // what is seen (a robot's visual geometry)
  std::vector<BodyPart> collision_parts;  // what is collided with (a robot's collision geometry)
  sdk::Viewpoint eyes;
  sdk::Viewpoint attention;
  std::optional<sdk::Viewpoint> pointing;
  sdk::Aabb box;  // of every part and the viewpoints
};

// The human model. Proportions of body segments as fractions of height (Drillis & Contini,
// as tabulated by Winter, "Biomechanics and Motor Control of Human Movement").
AgentBody humanBody(const Pose& base, const sdk::AgentState& state);

// A robot's kinematic tree and geometry, read from its URDF.
class RobotModel {
 public:
  struct Geometry {
    std::string link;
    Pose origin = Pose::Identity();  // in the link frame
    std::shared_ptr<const Shape> shape;
    sdk::Aabb local_box;
  };

  // Throws InputError naming the URDF file and the element at fault.
  // @p limits: what its mesh files may be. Loaded once per file while any robot uses it.
  static std::shared_ptr<const RobotModel> load(const std::string& urdf_path, const MeshLimits& limits = {});

  // World pose of every link for @p joints (as written in scenarios: degrees for revolute and
  // continuous joints, metres for prismatic ones; absent joints are at 0).
  std::map<std::string, Pose> linkPoses(const Pose& base, const std::map<std::string, double>& joints) const;

  bool hasLink(const std::string& name) const { return links_.count(name) != 0; }
  bool hasJoint(const std::string& name) const { return joints_.count(name) != 0; }
  const std::string& file() const { return file_; }
  const std::vector<Geometry>& visuals() const { return visuals_; }
  const std::vector<Geometry>& collisions() const { return collisions_; }

  struct Joint {
    enum class Type { Fixed, Revolute, Continuous, Prismatic } type = Type::Fixed;
    std::string parent, child;
    Pose origin = Pose::Identity();
    Vec3 axis = Vec3::UnitX();
    double lower = 0, upper = 0;  // radians or metres
  };
  const std::map<std::string, Joint>& joints() const { return joints_; }
  const std::string& root() const { return root_; }

 private:
  static std::shared_ptr<const RobotModel> parse(const std::string& urdf_path, const MeshLimits& limits);
  std::string file_;
  std::string root_;
  std::map<std::string, std::vector<std::string>> children_;  // link -> child joints
  std::map<std::string, Joint> joints_;
  std::map<std::string, bool> links_;
  std::vector<Geometry> visuals_;
  std::vector<Geometry> collisions_;
};

// A robot's body at its joint values: its links' visual geometry, its camera, and its
// pointing link. Without a model, a robot is a bare sensor: a camera and no parts.
AgentBody robotBody(const Pose& base, const AgentSpec& spec, const RobotModel* model, const sdk::AgentState& state);

// Checks that the joints, camera link and end effectors a spec names exist in the model and
// that its joint values are within the URDF's limits; throws UpdateError naming the spec's
// field (`joints.panda_joint2`, `camera.link`, `end_effectors[1]`).
void checkRobotSpec(const RobotModel& model, const AgentSpec& spec);

// What is wrong with @p value (degrees for a revolute joint, metres for a prismatic one) for
// joint @p name of @p model: not a joint of it, fixed, or outside the URDF's limits; "" when
// nothing is.
std::string jointValueProblem(const RobotModel& model, const std::string& name, double value);

// The value a joint of the URDF takes when none is given (degrees or metres): 0, or the
// nearest value within its limits when 0 is outside them (the Panda's joint 4).
double defaultJointValue(const RobotModel::Joint& joint);

// Proportions of the human model, shared by the body that occludes and the arms that reach.
struct HumanProportions {
  explicit HumanProportions(const sdk::AgentState& state);
  double height;
  bool sitting;
  double hip, shoulder, head_centre, head_radius;
  double thigh, upper_arm, forearm, hand;
  double half_shoulders, half_hips;
  // Sitting: the seat's height, how much the upper body drops, and how far forward of the
  // pelvis the knees (and the feet under them) are. Standing or sitting, the pose is the
  // floor point under the pelvis, so the upper body stays where it was when the posture
  // changes.
  double seat, lift, knee_x;
};

// Defaults of the paper: a human sees 180 x 135 degrees, attends a 30 degree cone, and points
// with a 30 degree cone.
inline constexpr double kHumanFovH = 180.0, kHumanFovV = 135.0, kHumanFoa = 30.0, kPointingAperture = 30.0;

}  // namespace vantage::core

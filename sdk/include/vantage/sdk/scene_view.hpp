#pragma once
/// @file scene_view.hpp
/// @brief The read-only view of the synchronized scene that a relation evaluates against.

#include <optional>
#include <string>
#include <vector>

#include "vantage/sdk/types.hpp"

namespace vantage::sdk {

/// An agent's pointing gesture.
struct Pointing {
  Pointing() = default;
  Pointing(std::string hand_, Vec3 target_, std::string target_entity_ = "")
      : hand(std::move(hand_)), target(std::move(target_)), target_entity(std::move(target_entity_)) {}
  std::string hand;  ///< "left" or "right" for humans, a link name for robots
  Vec3 target = Vec3::Zero();
  /// When set, the entity pointed at: `target` follows its centre as it moves.
  std::string target_entity;
};

/// What is known of an agent beyond its pose.
struct AgentState {
  double height = 1.75;                ///< humans: body height in metres
  Posture posture = Posture::Standing;
  std::optional<Vec3> gaze_target;     ///< absent: looking straight ahead, level
  /// When set, the entity looked at: `gaze_target` follows its centre as it moves.
  std::string gaze_entity;
  std::optional<Pointing> pointing;    ///< absent: not pointing
};

/// Read-only access to the entities of the scene. Every accessor taking an id throws
/// `std::out_of_range` naming the id when it is not in the scene. The host may record
/// which entities and aspects a relation reads, to check its declared dependencies.
class SceneView {
 public:
  virtual ~SceneView() = default;
  /// All entity ids, sorted.
  virtual std::vector<EntityId> entities() const = 0;
  /// True when @p id is in the scene.
  virtual bool contains(const EntityId& id) const = 0;
  /// Object, human or robot.
  virtual EntityKind kind(const EntityId& id) const = 0;
  /// False for furniture (`movable: false`).
  virtual bool movable(const EntityId& id) const = 0;
  /// The entity's pose in the world (reads Aspect::Pose).
  virtual Pose pose(const EntityId& id) const = 0;
  /// The entity's geometry in its own frame (reads Aspect::Shape).
  virtual const Shape& shape(const EntityId& id) const = 0;
  /// The world-aligned bounding box of the geometry in its current pose (reads Aspect::Pose
  /// and Aspect::Shape). An entity with no geometry has a zero-size box at its pose.
  virtual Aabb box(const EntityId& id) const = 0;
  /// Gaze, pointing, height and posture of an agent (reads Aspect::Gaze and Aspect::Pointing).
  virtual AgentState agent(const EntityId& id) const = 0;
};

/// Which of an agent's viewpoints.
enum class ViewKind {
  Eyes,       ///< the field of view, from the eyes (human) or the camera (robot)
  Attention,  ///< the field of attention, from the same point
  Pointing,   ///< from the pointing finger (or link), along the pointing direction; only while pointing
};

/// The angular extent of a view.
struct ViewField {
  enum class Shape {
    Rectangle,  ///< a camera image: horizontal x vertical degrees around the view axis
    Cone,       ///< a circular cone of `horizontal_deg` full aperture around the axis
  };
  Shape shape = Shape::Rectangle;
  double horizontal_deg = 60.0;
  double vertical_deg = 45.0;  ///< rectangles only
};

/// A virtual camera: its pose (looking along +x, y left, z up) and its field.
struct Viewpoint {
  Pose pose = Pose::Identity();
  ViewField field;
  std::vector<std::string> ignored_parts;  ///< the viewer's own body parts the camera sits in
};

/// The answer to "how much of the target does this viewpoint see?".
struct Visibility {
  enum class Status { OutOfField, Occluded, Seen };
  /// `|P(E) ∩ P(O)| / |P(O)|`: the share of the target's projection (solid angle) that is
  /// inside the field and not hidden by other geometry.
  double ratio = 0.0;
  /// The share of the target's projection inside the field, hidden or not.
  double in_field = 0.0;
  Status status = Status::OutOfField;
  /// Entities hiding part of the target, with the share of its projection each hides,
  /// largest first. The viewer itself appears when its own body hides the target.
  std::vector<std::pair<EntityId, double>> occluders;
  /// Rays that hit the target when cast against it alone (the size of P(O)).
  int samples = 0;
};

/// Printable name of a visibility status ("out_of_field", "occluded", "seen").
inline const char* toString(Visibility::Status s) {
  switch (s) {
    case Visibility::Status::OutOfField: return "out_of_field";
    case Visibility::Status::Occluded: return "occluded";
    case Visibility::Status::Seen: return "seen";
  }
  return "?";
}

/// How hard reachability searches (see GeometryQueries::reach).
struct ReachOptions {
  /// τ: the end effector's reference point must get within this distance of the target's
  /// centre (metres).
  double tolerance = 0.05;
  /// The search's budget: inverse-kinematics runs per query, over all end effectors. The
  /// search stops at the first collision-free posture; `false+` means the budget ran out
  /// with colliding postures only.
  int max_solves = 32;
  /// How far the agent's body may already overlap furniture (`movable: false`) before it
  /// reaches (a perceived body is noisy, metres): that overlap is no collision, only contacts
  /// the reaching motion adds are. Beyond it the answer is `false+` with a reason.
  double start_overlap = 0.03;
};

/// The answer to "can this agent reach that object?" (paper formula 4).
struct Reach {
  enum class Status {
    Reachable,    ///< an end effector within the tolerance of the target's centre, collision-free
    InCollision,  ///< within the tolerance only in postures that collide ("false+")
    TooFar,       ///< no end effector gets within the tolerance ("false-")
  };
  Status status = Status::TooFar;
  double distance = 0.0;        ///< from the best posture's end effector to the target's centre
  std::string end_effector;     ///< the end effector used ("right_hand", "panda_link8"...)
  std::vector<EntityId> blockers;  ///< what the least-penetrating in-reach posture collides with
  /// Of a `false+`: how deep the least-penetrating posture goes into its blockers (metres).
  double depth = 0.0;
  bool solved = false;          ///< false when ruled out without running the solver
  int solves = 0;               ///< inverse-kinematics runs the search used
  /// The posture found (of `true`), or the least-penetrating one (of `false+`): the joints of
  /// the end effector's chain, root first, and their values (radians or metres). Empty for
  /// `false-`.
  std::vector<std::string> joints;
  std::vector<double> posture;
  /// Where that posture puts the end effector's reference point, in the world frame.
  Pose end_effector_pose = Pose::Identity();
  /// Furniture the agent's body overlapped before reaching, within ReachOptions::start_overlap,
  /// and by how much: tolerated, and said.
  struct Overlap {
    EntityId entity;
    double depth = 0.0;  ///< metres
  };
  std::vector<Overlap> start_overlaps;
  /// Why a `false+` needed no search ("agent inside TABLE": its body overlaps the furniture by
  /// more than the tolerance); "" otherwise.
  std::string reason;
};

/// Printable value of a reach status as it appears in facts ("true", "false+", "false-").
inline const char* toString(Reach::Status s) {
  switch (s) {
    case Reach::Status::Reachable: return "true";
    case Reach::Status::InCollision: return "false+";
    case Reach::Status::TooFar: return "false-";
  }
  return "?";
}

/// Geometric questions the core answers with its back ends, so that plugins never depend on
/// a particular collision or ray-casting library.
class GeometryQueries {
 public:
  virtual ~GeometryQueries() = default;
  /// Smallest distance in metres between the geometries of two entities in their current
  /// poses; 0 when they touch or overlap (reads Pose and Shape of both).
  virtual double distance(const EntityId& a, const EntityId& b) const = 0;

  /// One of an agent's viewpoints, from its body model: eyes or camera (with the agent's
  /// field of view), the same point with its field of attention, or its pointing finger
  /// (absent while it does not point). Reads the agent's pose, shape, gaze and pointing.
  virtual std::optional<Viewpoint> viewpoint(const EntityId& agent, ViewKind kind) const = 0;

  /// How much of @p target @p viewer sees from @p from, by ray casting against all the
  /// geometry of the scene (objects, furniture, every agent's body, the viewer's own body
  /// but its `ignored_parts`). Seen when the ratio exceeds @p threshold. Reads the target's
  /// pose and shape; occluders are covered by a `Role::Between` dependency.
  virtual Visibility visibility(const EntityId& viewer, const Viewpoint& from, const EntityId& target,
                                double threshold) const = 0;

  /// The first entity the axis of @p from meets (the ray from its origin along its forward,
  /// x, direction), skipping @p viewer's `ignored_parts`; nullopt when it meets nothing.
  /// What a pointing finger's axis meets is what it points at, however close (the cone's
  /// share decides among what lies off the axis). Reads what lies along the ray (covered by a
  /// `Role::Between` dependency).
  virtual std::optional<EntityId> alongAxis(const EntityId& viewer, const Viewpoint& from) const = 0;

  /// Whether @p agent can reach @p target from its own body: a search for a collision-free
  /// posture that puts an end effector's reference point within `options.tolerance` of the
  /// target's centre. Each run of generalized inverse kinematics (damped least squares, joint
  /// limits, a null-space pull towards a comfortable posture, and a null-space push of the
  /// links away from obstacles by signed distance) starts from a seed: the previous answer's
  /// posture for this agent and target, the comfortable posture, approaches from above and
  /// from the agent's side, then random postures within the limits. The target is never an
  /// obstacle; everything else is, and so are the agent's own non-adjacent links. Reads the
  /// agent's pose and shape and the target's pose and shape; the environment is any entity.
  virtual Reach reach(const EntityId& agent, const EntityId& target, const ReachOptions& options) const = 0;

  /// reach() with the default budget and tolerance @p tolerance.
  Reach reach(const EntityId& agent, const EntityId& target, double tolerance) const {
    ReachOptions options;
    options.tolerance = tolerance;
    return reach(agent, target, options);
  }
};

}  // namespace vantage::sdk

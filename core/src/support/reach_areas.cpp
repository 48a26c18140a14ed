#include "support/reach_areas.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "queries/geometry.hpp"
#include "support/reach_truth.hpp"
#include "world/bodies.hpp"

namespace vantage::core::reach_areas {

const char* toString(Area a) {
  switch (a) {
    case Area::Normal: return "normal";
    case Area::Maximum: return "maximum";
    case Area::Beyond: return "beyond";
  }
  return "?";
}

const char* toString(Context c) { return c == Context::Alone ? "alone" : "furnished"; }

namespace {
constexpr double kTableTop = 0.72, kTableThickness = 0.04, kTableDepth = 0.9, kTableWidth = 1.6;
constexpr double kStandingTarget = 0.05, kSittingTarget = 0.06;

Pose facing(const Vec3& at, double yaw) {
  Pose p = Pose::Identity();
  p.translation() = at;
  p.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  return p;
}

// Ids that say nothing, so that no answer can depend on them.
class Names {
 public:
  explicit Names(std::uint64_t seed) : rng_(seed) {}
  std::string operator()(const char* prefix) {
    std::string s = prefix;
    for (int i = 0; i < 6; ++i) s += static_cast<char>('A' + rng_() % 26);
    return s;
  }
  std::mt19937_64& rng() { return rng_; }

 private:
  std::mt19937_64 rng_;
};

// The room around a person at the origin facing +x, none of it within the arms' way: a robot
// on a pedestal and a shelf in front beyond @p front, another person, a shelf behind, a chair,
// boxes on the floor. Added with @p subject and @p target in a random order.
void furnish(Scene& scene, std::vector<Entity> entities, const std::shared_ptr<const RobotModel>& robot_model,
             double front, bool sitting, Names& names) {
  auto box = [&](const char* prefix, const Vec3& size, const Vec3& centre, bool movable) {
    entities.push_back(reach_truth::box(names(prefix), size, centre, movable));
  };
  if (robot_model) {
    const double base = sitting ? kTableTop : 0.75;
    box("P", {0.3, 0.3, base}, {front + 0.25, 0.1, 0.5 * base}, false);
    Entity robot = reach_truth::panda(names("R"), robot_model, {front + 0.25, 0.1, base});
    robot.pose.linear() = Eigen::AngleAxisd(M_PI, Vec3::UnitZ()).toRotationMatrix();
    entities.push_back(std::move(robot));
  }
  box("S", {0.4, 1.2, 1.8}, {front + 0.9, -0.2, 0.9}, false);
  Entity other = reach_truth::human(names("H"), 1.7, sitting);
  other.pose = facing({sitting ? front - 0.4 : 0.2, 1.3, 0}, -M_PI / 2);
  entities.push_back(std::move(other));
  box("S", {0.35, 1.0, 1.8}, {-1.1, 0.3, 0.9}, false);
  box("C", {0.45, 0.45, 0.9}, {-0.3, -1.0, 0.45}, true);
  std::uniform_real_distribution<double> angle(0, 2 * M_PI), radius(1.4, 3.0), size(0.05, 0.5);
  for (int i = 0; i < 6; ++i) {
    const double a = angle(names.rng()), r = radius(names.rng()), s = size(names.rng());
    box("B", {s, s, s}, {r * std::cos(a), r * std::sin(a), s / 2}, names.rng()() % 2 == 0);
  }
  std::shuffle(entities.begin(), entities.end(), names.rng());
  for (auto& e : entities) scene.add(std::move(e));
}

std::shared_ptr<const RobotModel> robotOf(const Options& options) {
  return options.panda_urdf.empty() ? nullptr : RobotModel::load(options.panda_urdf);
}

// One person's scene, built once (the furniture's collision geometry with it), and a fresh
// target for each question: no answer is a warm start of the one before.
class Session {
 public:
  Session(Context context, Names& names, ReachSearch::PersonModel model)
      : context_(context), names_(names), geometry_(scene_) {
    geometry_.setPersonModel(model);
  }
  std::string name(const char* prefix, const char* plain) {
    return context_ == Context::Furnished ? names_(prefix) : plain + std::to_string(counter_++);
  }
  void build(std::vector<Entity> entities, const std::shared_ptr<const RobotModel>& robot, double front, bool sitting) {
    if (context_ == Context::Furnished) furnish(scene_, std::move(entities), robot, front, sitting, names_);
    else for (auto& e : entities) scene_.add(std::move(e));
  }
  Outcome ask(const EntityId& person, const Vec3& at, double size, const sdk::ReachOptions& options) {
    const std::string target = name("T", "TARGET");
    scene_.add(reach_truth::box(target, Vec3::Constant(size), at));
    geometry_.sync();
    Outcome o;
    const auto started = std::chrono::steady_clock::now();
    o.answer = geometry_.reach(person, target, options);
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    scene_.remove(target);
    o.context = context_;
    o.target = at;
    return o;
  }

 private:
  Context context_;
  Names& names_;
  Scene scene_;
  Geometry geometry_;
  int counter_ = 0;
};
}  // namespace

std::vector<Outcome> standing(const Options& options, Context context) {
  std::vector<Outcome> out;
  Names names(options.seed);
  const auto robot = robotOf(options);
  for (const double h : options.heights) {
    const double torso_front = 0.055 * h, half_breadth = 0.115 * h;  // biacromial breadth 0.23 h
    Session session(context, names, options.person_model);
    const std::string person = session.name("P", "PERSON");
    session.build({reach_truth::human(person, h, false)}, robot, 1.4, false);
    for (const double ahead : {0.15, 0.25, 0.35, 0.45})
      for (int across = 0; across < 5; ++across)
        for (const double z : {0.90, 1.025, 1.15, 1.275, 1.40}) {
          const Vec3 at(torso_front + ahead, -half_breadth + across * 0.5 * half_breadth, z);
          Outcome o = session.ask(person, at, kStandingTarget, options.reach);
          o.family = "standing";
          o.height = h;
          o.area = Area::Normal;
          out.push_back(std::move(o));
        }
  }
  return out;
}

std::vector<Outcome> sitting(const Options& options, Context context) {
  std::vector<Outcome> out;
  Names names(options.seed + 1);
  const auto robot = robotOf(options);
  for (const double h : options.heights) {
    sdk::AgentState state;
    state.height = h;
    state.posture = sdk::Posture::Sitting;
    const HumanProportions body(state);
    const double shoulder_z = body.seat + (body.shoulder - body.hip);
    const double normal = kElbowGrip * h, maximum = kShoulderGrip * h;
    const double beyond = (1 + kLongArm) * maximum + options.reach.tolerance;
    for (const double gap : options.table_gaps) {
      const double edge = 0.055 * h + gap;
      Session session(context, names, options.person_model);
      const std::string person = session.name("P", "PERSON");
      session.build({reach_truth::human(person, h, true),
                     reach_truth::box(session.name("D", "TABLE"), {kTableDepth, kTableWidth, kTableThickness},
                                      {edge + 0.5 * kTableDepth, 0, kTableTop - 0.5 * kTableThickness}, false)},
                    robot, edge + kTableDepth, true);
      for (double x = edge + 0.04; x <= edge + kTableDepth - 0.04 + 1e-9; x += options.grid)
        for (double y = -0.5 * kTableWidth + 0.04; y <= 0.5 * kTableWidth - 0.04 + 1e-9; y += options.grid) {
          const Vec3 at(x, y, kTableTop + 0.5 * kSittingTarget);
          double to_elbow = INFINITY, to_shoulder = INFINITY;
          for (const int side : {1, -1}) {
            const Vec3 shoulder(0, side * body.half_shoulders, shoulder_z);
            to_shoulder = std::min(to_shoulder, (at - shoulder).norm());
            to_elbow = std::min(to_elbow, (at - (shoulder - Vec3(0, 0, body.upper_arm))).norm());
          }
          Area area;
          if (to_elbow <= normal) area = Area::Normal;
          else if (to_shoulder <= maximum) area = Area::Maximum;
          else if (to_shoulder > beyond) area = Area::Beyond;
          else continue;  // a long arm's margin: either answer is right
          Outcome o = session.ask(person, at, kSittingTarget, options.reach);
          o.family = "sitting";
          o.height = h;
          o.gap = gap;
          o.area = area;
          out.push_back(std::move(o));
        }
    }
  }
  return out;
}

Tally tally(const std::vector<Outcome>& outcomes, Area area) {
  Tally t;
  for (const auto& o : outcomes) {
    if (o.area != area) continue;
    ++t.cases;
    if (o.answer.status == sdk::Reach::Status::Reachable) ++t.reachable;
    else if (o.answer.status == sdk::Reach::Status::InCollision) ++t.false_plus;
    else ++t.false_minus;
  }
  return t;
}

}  // namespace vantage::core::reach_areas

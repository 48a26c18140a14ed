#include "scenes.hpp"

#include <cmath>

#include "vantage/sdk/testing/scene_builder.hpp"

namespace vantage::bench {
namespace {
using sdk::testing::poseAt;
}  // namespace

// ---- scenes ---------------------------------------------------------------------------------







// A floor, walls and ceiling as one mesh of many small triangles (a scanned room's worth).
sdk::MeshShape roomMesh(double half, double height, int cells) {
  sdk::MeshShape m;
  m.path = "procedural-room";
  auto quad = [&](Vec3 o, Vec3 u, Vec3 v) {
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    for (int i = 0; i <= cells; ++i)
      for (int j = 0; j <= cells; ++j) m.vertices.push_back(o + u * (double(i) / cells) + v * (double(j) / cells));
    for (int i = 0; i < cells; ++i)
      for (int j = 0; j < cells; ++j) {
        const std::uint32_t a = base + i * (cells + 1) + j, b = a + 1, c = a + (cells + 1), d = c + 1;
        m.triangles.push_back({a, c, b});
        m.triangles.push_back({b, c, d});
      }
  };
  const double h = height;
  quad({-half, -half, 0}, {2 * half, 0, 0}, {0, 2 * half, 0});        // floor
  quad({-half, -half, h}, {0, 2 * half, 0}, {2 * half, 0, 0});        // ceiling
  quad({-half, -half, 0}, {0, 0, h}, {2 * half, 0, 0});               // walls
  quad({-half, half, 0}, {2 * half, 0, 0}, {0, 0, h});
  quad({-half, -half, 0}, {0, 2 * half, 0}, {0, 0, h});
  quad({half, -half, 0}, {0, 0, h}, {0, 2 * half, 0});
  return m;
}

BuiltScene buildScene(const SceneSpec& spec, unsigned seed) {
  std::mt19937 rng(seed);
  BuiltScene s;
  const int tables = std::max(1, spec.objects / 25);
  s.room = std::max(2.5, 1.5 * std::sqrt(double(tables)) + 1.5);
  const int per_row = static_cast<int>(std::ceil(std::sqrt(double(tables))));
  for (int t = 0; t < tables; ++t) {
    const double x = (t % per_row - (per_row - 1) / 2.0) * 2.2, y = (t / per_row - (per_row - 1) / 2.0) * 1.8;
    Table table{{x, y, 0.725}, {1.4, 0.9, 0.05}};
    s.tables.push_back(table);
    s.furniture.push_back({"TABLE" + std::to_string(t), sdk::BoxShape{table.size}, poseAt(table.centre), false});
  }
  if (spec.mesh_room) s.furniture.push_back({"ROOM", roomMesh(s.room + 1.0, 3.0, 90), poseAt({0, 0, 0}), false});
  std::uniform_real_distribution<double> u(-1, 1), size(0.04, 0.14);
  std::uniform_int_distribution<int> kind(0, 2), pick_table(0, tables - 1);
  for (int i = 0; i < spec.objects; ++i) {
    const Table& t = s.tables[pick_table(rng)];
    const double a = size(rng), b = size(rng), c = size(rng);
    Shape shape;
    double half_height = c / 2;
    switch (kind(rng)) {
      case 0: shape = sdk::BoxShape{{a, b, c}}; break;
      case 1: shape = sdk::CylinderShape{a / 2, c}; break;
      default: shape = sdk::SphereShape{a / 2}; half_height = a / 2; break;
    }
    const Vec3 at{t.centre.x() + u(rng) * (t.size.x() / 2 - 0.1), t.centre.y() + u(rng) * (t.size.y() / 2 - 0.1),
                  t.centre.z() + t.size.z() / 2 + half_height + 0.001};
    s.objects.push_back({"OBJ" + std::to_string(i), shape, poseAt(at), true});
  }
  for (int i = 0; i < spec.agents; ++i) {
    AgentSpec a;
    a.id = (i == 0 ? "ROBOT" : "HUMAN") + std::to_string(i);
    a.kind = i == 0 ? EntityKind::Robot : EntityKind::Human;
    const double angle = 2 * M_PI * i / spec.agents + 0.3;
    const double r = s.room - 0.5;
    const Vec3 at{r * std::cos(angle), r * std::sin(angle), 0};
    a.pose = poseAt(at, {0, 0, angle * 180 / M_PI + 180});  // facing the middle
    if (a.kind == EntityKind::Robot) {
      CameraSpec cam;
      cam.offset = poseAt({0, 0, 1.3}, {0, 25, 0});
      a.camera = cam;
    }
    s.agents.push_back(a);
  }
  return s;
}

// ---- traces ---------------------------------------------------------------------------------

const char* traceName(Trace t) {
  switch (t) {
    case Trace::OneObject: return "one object moves";
    case Trace::SeveralObjects: return "5 objects move";
    case Trace::Gaze: return "an agent's gaze turns";
    case Trace::Walk: return "an agent walks";
  }
  return "";
}

const char* traceKey(Trace t) {
  switch (t) {
    case Trace::OneObject: return "one";
    case Trace::SeveralObjects: return "several";
    case Trace::Gaze: return "gaze";
    case Trace::Walk: return "walk";
  }
  return "";
}

Mover::Mover(const BuiltScene& s, unsigned seed) : scene(s), rng(seed), walker(s.agents.back().pose) {
  for (const auto& o : s.objects) poses.push_back(o.pose);
}

void Mover::moveObject(Engine& e) {
  std::uniform_int_distribution<std::size_t> which(0, poses.size() - 1);
  std::uniform_real_distribution<double> d(-0.05, 0.05);
  const std::size_t i = which(rng);
  Pose p = poses[i];
  p.translation() += Vec3{d(rng), d(rng), 0};
  poses[i] = p;
  e.move(scene.objects[i].id, p);
}

void Mover::apply(Trace trace, Engine& e) {
  switch (trace) {
    case Trace::OneObject: moveObject(e); break;
    case Trace::SeveralObjects:
      for (int k = 0; k < 5; ++k) moveObject(e);
      break;
    case Trace::Gaze: {
      std::uniform_int_distribution<std::size_t> which(0, poses.size() - 1);
      e.setGaze(scene.agents.back().id, poses[which(rng)].translation());
      break;
    }
    case Trace::Walk: {
      // Back and forth along the agent's facing direction, 3 cm per update.
      const double dir = (walk_step++ / 40) % 2 == 0 ? 1.0 : -1.0;
      walker.translation() += walker.linear() * Vec3{0.03 * dir, 0, 0};
      e.move(scene.agents.back().id, walker);
      break;
    }
  }
}

}  // namespace vantage::bench

// vantage-bench: the real engine on procedural, seeded scenes and motion traces, side by side
// with a naive baseline (every pair recomputed at every update) whose facts must equal the
// engine's before any timing counts, and with raw Embree ray throughput on the same boxes.
#include <CLI/CLI.hpp>
#include <embree3/rtcore.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "vantage/engine.hpp"
#include "vantage/error.hpp"
#include "vantage/sdk/testing/scene_builder.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using vantage::Vec3;
using vantage::sdk::testing::poseAt;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// ---- scenes ---------------------------------------------------------------------------------

struct SceneSpec {
  std::string name;
  int agents = 2;
  int objects = 6;
  bool mesh_room = false;
};

struct Table {
  Vec3 centre;
  Vec3 size;
};

struct BuiltScene {
  std::vector<vantage::ObjectSpec> furniture;
  std::vector<vantage::ObjectSpec> objects;  // movable
  std::vector<vantage::AgentSpec> agents;
  std::vector<Table> tables;
  double room = 4.0;  // half-width of the floor
};

// A floor, walls and ceiling as one mesh of many small triangles (a scanned room's worth).
vantage::sdk::MeshShape roomMesh(double half, double height, int cells) {
  vantage::sdk::MeshShape m;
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
    s.furniture.push_back({"TABLE" + std::to_string(t), vantage::sdk::BoxShape{table.size}, poseAt(table.centre), false});
  }
  if (spec.mesh_room) s.furniture.push_back({"ROOM", roomMesh(s.room + 1.0, 3.0, 90), poseAt({0, 0, 0}), false});
  std::uniform_real_distribution<double> u(-1, 1), size(0.04, 0.14);
  std::uniform_int_distribution<int> kind(0, 2), pick_table(0, tables - 1);
  for (int i = 0; i < spec.objects; ++i) {
    const Table& t = s.tables[pick_table(rng)];
    const double a = size(rng), b = size(rng), c = size(rng);
    vantage::Shape shape;
    double half_height = c / 2;
    switch (kind(rng)) {
      case 0: shape = vantage::sdk::BoxShape{{a, b, c}}; break;
      case 1: shape = vantage::sdk::CylinderShape{a / 2, c}; break;
      default: shape = vantage::sdk::SphereShape{a / 2}; half_height = a / 2; break;
    }
    const Vec3 at{t.centre.x() + u(rng) * (t.size.x() / 2 - 0.1), t.centre.y() + u(rng) * (t.size.y() / 2 - 0.1),
                  t.centre.z() + t.size.z() / 2 + half_height + 0.001};
    s.objects.push_back({"OBJ" + std::to_string(i), shape, poseAt(at), true});
  }
  for (int i = 0; i < spec.agents; ++i) {
    vantage::AgentSpec a;
    a.id = (i == 0 ? "ROBOT" : "HUMAN") + std::to_string(i);
    a.kind = i == 0 ? vantage::EntityKind::Robot : vantage::EntityKind::Human;
    const double angle = 2 * M_PI * i / spec.agents + 0.3;
    const double r = s.room - 0.5;
    const Vec3 at{r * std::cos(angle), r * std::sin(angle), 0};
    a.pose = poseAt(at, {0, 0, angle * 180 / M_PI + 180});  // facing the middle
    if (a.kind == vantage::EntityKind::Robot) {
      vantage::CameraSpec cam;
      cam.offset = poseAt({0, 0, 1.3}, {0, 25, 0});
      a.camera = cam;
    }
    s.agents.push_back(a);
  }
  return s;
}

// ---- traces ---------------------------------------------------------------------------------

enum class Trace { OneObject, SeveralObjects, Gaze, Walk };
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

struct Mover {
  const BuiltScene& scene;
  std::mt19937 rng;
  std::vector<vantage::Pose> poses;  // objects' current poses
  vantage::Pose walker;
  int walk_step = 0;

  Mover(const BuiltScene& s, unsigned seed) : scene(s), rng(seed), walker(s.agents.back().pose) {
    for (const auto& o : s.objects) poses.push_back(o.pose);
  }

  void moveObject(vantage::Engine& e) {
    std::uniform_int_distribution<std::size_t> which(0, poses.size() - 1);
    std::uniform_real_distribution<double> d(-0.05, 0.05);
    const std::size_t i = which(rng);
    vantage::Pose p = poses[i];
    p.translation() += Vec3{d(rng), d(rng), 0};
    poses[i] = p;
    e.move(scene.objects[i].id, p);
  }

  void apply(Trace trace, vantage::Engine& e) {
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
};

// ---- measurement ----------------------------------------------------------------------------

struct Stats {
  std::vector<double> samples;
  // Nearest rank: the smallest sample with at least q of the samples at or below it.
  double pct(double q) const {
    if (samples.empty()) return 0;
    std::vector<double> s = samples;
    std::sort(s.begin(), s.end());
    const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(s.size())));
    return s[std::clamp<std::size_t>(rank, 1, s.size()) - 1];
  }
  double max() const { return samples.empty() ? 0 : *std::max_element(samples.begin(), samples.end()); }
};

std::set<std::string> keys(const std::vector<vantage::sdk::Fact>& facts) {
  std::set<std::string> out;
  for (const auto& f : facts) out.insert("[" + f.model + "] " + f.subject + " " + f.predicate + " " + f.object);
  return out;
}

struct TraceResult {
  std::string scene;
  Trace trace;
  Stats incremental, naive;
  std::size_t checked = 0;
  std::map<std::string, std::uint64_t> evaluations;  // pairs evaluated over the trace, per relation
};

long rssKiB() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));  // peak resident size
  return 0;
}

vantage::Deployment withoutReachability() {
  vantage::Deployment d;
  vantage::RelationSetting off;
  off.name = "reachable";
  off.enabled = false;
  d.relations["reachable"] = off;
  return d;
}

std::unique_ptr<vantage::Engine> makeEngine(const BuiltScene& s, const vantage::EngineOptions& options,
                                            const vantage::Deployment& d) {
  auto e = std::make_unique<vantage::Engine>(d, options);
  for (const auto& a : s.agents) e->addAgent(a);
  for (const auto& o : s.furniture) e->addObject(o);
  for (const auto& o : s.objects) e->addObject(o);
  return e;
}

// Runs @p updates updates of @p trace; the baseline is timed (and its facts compared) every
// @p naive_every updates. Returns false when the baseline's facts differ from the engine's.
bool runTrace(const BuiltScene& s, const std::string& scene_name, Trace trace, int updates, int naive_every,
              const vantage::EngineOptions& options, unsigned seed, TraceResult& out, double& first_full_ms) {
  auto engine = makeEngine(s, options, withoutReachability());
  const auto t0 = Clock::now();
  engine->step(0.0);
  first_full_ms = msSince(t0);
  Mover mover(s, seed);
  out.scene = scene_name;
  out.trace = trace;
  for (int u = 1; u <= updates; ++u) {
    mover.apply(trace, *engine);
    const auto a = Clock::now();
    engine->step(0.1 * u);
    out.incremental.samples.push_back(msSince(a));
    for (const auto& [name, n] : engine->lastStepEvaluations()) out.evaluations[name] += n;
    if (u % naive_every != 0) continue;
    const auto b = Clock::now();
    const auto naive = engine->recomputeAll();
    out.naive.samples.push_back(msSince(b));
    const auto want = keys(naive), got = keys(engine->statedFacts());
    if (want != got) {
      std::cerr << "vantage-bench: " << scene_name << ", " << traceName(trace) << ", update " << u
                << ": the engine's facts differ from the naive baseline's:\n";
      int shown = 0;
      for (const auto& f : want)
        if (!got.count(f) && shown++ < 10) std::cerr << "  missing " << f << "\n";
      for (const auto& f : got)
        if (!want.count(f) && shown++ < 20) std::cerr << "  extra   " << f << "\n";
      return false;
    }
    ++out.checked;
  }
  return true;
}

// Raw Embree: rays from the agents' eye height towards the objects, on the same boxes
// (cylinders and spheres as their boxes), cast one at a time and 16 at a time.
struct Ceiling {
  double single_mrays = 0, packet_mrays = 0;
};

Ceiling rayCeiling(const BuiltScene& s, unsigned seed) {
  RTCDevice device = rtcNewDevice(nullptr);
  RTCScene scene = rtcNewScene(device);
  auto addBox = [&](const Vec3& c, const Vec3& size) {
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 8));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), 12));
    for (int i = 0; i < 8; ++i) {
      v[3 * i + 0] = float(c.x() + ((i & 1) ? 0.5 : -0.5) * size.x());
      v[3 * i + 1] = float(c.y() + ((i & 2) ? 0.5 : -0.5) * size.y());
      v[3 * i + 2] = float(c.z() + ((i & 4) ? 0.5 : -0.5) * size.z());
    }
    const unsigned faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                   {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (int f = 0; f < 12; ++f)
      for (int k = 0; k < 3; ++k) idx[3 * f + k] = faces[f][k];
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
  };
  auto boxOf = [](const vantage::Shape& shape) -> Vec3 {
    if (auto* b = std::get_if<vantage::sdk::BoxShape>(&shape)) return b->size;
    if (auto* c = std::get_if<vantage::sdk::CylinderShape>(&shape)) return {2 * c->radius, 2 * c->radius, c->height};
    if (auto* sp = std::get_if<vantage::sdk::SphereShape>(&shape)) return Vec3::Constant(2 * sp->radius);
    return Vec3::Zero();
  };
  for (const auto& o : s.furniture)
    if (!std::holds_alternative<vantage::sdk::MeshShape>(o.shape)) addBox(o.pose.translation(), boxOf(o.shape));
  for (const auto& o : s.objects) addBox(o.pose.translation(), boxOf(o.shape));
  rtcCommitScene(scene);

  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> which(0, s.objects.size() - 1), agent(0, s.agents.size() - 1);
  std::uniform_real_distribution<double> jitter(-0.03, 0.03);
  const int n = 1 << 20;
  std::vector<Vec3> origins(n), dirs(n);
  for (int i = 0; i < n; ++i) {
    origins[i] = s.agents[agent(rng)].pose.translation() + Vec3{0, 0, 1.6};
    const Vec3 target = s.objects[which(rng)].pose.translation() + Vec3{jitter(rng), jitter(rng), jitter(rng)};
    dirs[i] = (target - origins[i]).normalized();
  }
  RTCIntersectContext context;
  Ceiling c;
  std::uint64_t hits = 0;
  auto t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    rtcInitIntersectContext(&context);
    RTCRayHit rh{};
    rh.ray.org_x = float(origins[i].x()), rh.ray.org_y = float(origins[i].y()), rh.ray.org_z = float(origins[i].z());
    rh.ray.dir_x = float(dirs[i].x()), rh.ray.dir_y = float(dirs[i].y()), rh.ray.dir_z = float(dirs[i].z());
    rh.ray.tnear = 0, rh.ray.tfar = 1e30f, rh.ray.mask = ~0u;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene, &context, &rh);
    hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
  }
  c.single_mrays = n / msSince(t0) / 1000.0;
  t0 = Clock::now();
  for (int i = 0; i < n; i += 16) {
    rtcInitIntersectContext(&context);
    // Embree wants both 64-byte aligned.
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    for (int k = 0; k < 16; ++k) {
      valid[k] = -1;
      rh.ray.org_x[k] = float(origins[i + k].x()), rh.ray.org_y[k] = float(origins[i + k].y());
      rh.ray.org_z[k] = float(origins[i + k].z());
      rh.ray.dir_x[k] = float(dirs[i + k].x()), rh.ray.dir_y[k] = float(dirs[i + k].y());
      rh.ray.dir_z[k] = float(dirs[i + k].z());
      rh.ray.tnear[k] = 0, rh.ray.tfar[k] = 1e30f, rh.ray.mask[k] = ~0u, rh.ray.time[k] = 0, rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, scene, &context, &rh);
    for (int k = 0; k < 16; ++k) hits += rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
  }
  c.packet_mrays = n / msSince(t0) / 1000.0;
  rtcReleaseScene(scene);
  rtcReleaseDevice(device);
  if (hits == 0) std::cerr << "vantage-bench: no ray of the ceiling hit anything\n";
  return c;
}

// Reachability on the Panda: targets spread over its workspace, and an obvious false- (far
// out of reach), each timed as one engine query.
struct ReachResult {
  int queries = 0, reached = 0;
  double per_query_us = 0, obvious_false_us = 0;
};

ReachResult reachBench(const std::string& urdf, const vantage::EngineOptions& options, unsigned seed, int targets) {
  vantage::Engine e(vantage::Deployment{}, options);
  vantage::AgentSpec panda;
  panda.id = "PANDA";
  panda.kind = vantage::EntityKind::Robot;
  panda.urdf = urdf;
  panda.pose = poseAt({0, 0, 0.75});
  panda.end_effectors = {"panda_link8"};
  e.addAgent(panda);
  e.addObject({"TABLE", vantage::sdk::BoxShape{{1.2, 1.2, 0.05}}, poseAt({0.4, 0, 0.725}), false});
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(0.25, 0.7), y(-0.45, 0.45), z(0.8, 1.3);
  // One target, moved to each place in turn: the scene stays the same size.
  e.addObject({"TARGET", vantage::sdk::BoxShape{{0.04, 0.04, 0.04}}, poseAt({0.4, 0, 1.0}), true});
  e.addObject({"FAR", vantage::sdk::BoxShape{{0.04, 0.04, 0.04}}, poseAt({5, 0, 1}), true});
  e.step(0.0);
  ReachResult r;
  double total_ms = 0;
  for (int i = 0; i < targets; ++i) {
    e.move("TARGET", poseAt({x(rng), y(rng), z(rng)}));
    e.step(1.0 + i);
    const auto t0 = Clock::now();
    for (const auto& f : e.query("reachable", "PANDA", "TARGET", 1.0 + i)) (void)f;
    total_ms += msSince(t0);
    for (const auto& f : e.facts("PANDA"))
      if (f.subject == "TARGET" && f.predicate == "isReachable" && f.object == "true") ++r.reached;
    ++r.queries;
  }
  r.per_query_us = total_ms * 1000.0 / targets;
  const int far_queries = 200;
  const auto t0 = Clock::now();
  for (int i = 0; i < far_queries; ++i) e.query("reachable", "PANDA", "FAR", 1.0 + targets + i);
  r.obvious_false_us = msSince(t0) * 1000.0 / far_queries;
  return r;
}

std::string fmt(double v, int precision = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(precision) << v;
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vantage-bench: the engine against a naive baseline and the ray ceiling, on seeded scenes"};
  bool smoke = false;
  unsigned seed = 7;
  int updates = 300;
  std::string report, only, urdf;
  std::vector<std::string> plugin_paths;
  app.add_option("--panda", urdf, "the Panda URDF, for the reachability figures (examples/robots/panda/panda_arm.urdf)");
  app.add_flag("--smoke", smoke, "the smallest scene, 20 updates per trace: outputs compared, nothing judged");
  app.add_option("--seed", seed, "seed of the scenes and traces");
  app.add_option("--updates", updates, "updates per trace");
  app.add_option("--scene", only, "only this scene: table, medium or large");
  app.add_option("--report", report, "write the results as a Markdown table to this file");
  app.add_option("--plugin-path", plugin_paths, "extra plugin directory");
  std::string only_trace;
  int baseline_every = 0;
  app.add_option("--baseline-every", baseline_every,
                 "time the naive baseline (and compare facts) every Nth update (default: every update; every 10th on the large scene)");
  app.add_option("--trace", only_trace, "only this trace: one, several, gaze or walk");
  CLI11_PARSE(app, argc, argv);

  vantage::EngineOptions options;
  options.plugin_paths = plugin_paths;
  std::vector<SceneSpec> scenes{{"table", 2, 6, false}, {"medium", 3, 100, false}, {"large", 10, 1000, true}};
  if (smoke) {
    scenes.resize(1);
    updates = 20;
  }
  if (!only.empty()) {
    scenes.erase(std::remove_if(scenes.begin(), scenes.end(), [&](const SceneSpec& s) { return s.name != only; }),
                 scenes.end());
    if (scenes.empty()) {
      std::cerr << "vantage-bench: --scene " << only << ": no such scene (table, medium, large)\n";
      return 2;
    }
  }

  std::ostringstream md;
  md << "| scene | agents / objects | trace | engine p50 / p99 / max (ms) | naive p50 / p99 / max (ms) | p99 speed-up | checked |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  bool all_equal = true;
  std::map<std::string, TraceResult> one_object;  // per scene: the one-object-moves trace
  std::optional<ReachResult> reach;
  try {
    for (const auto& spec : scenes) {
      const BuiltScene s = buildScene(spec, seed);
      for (Trace trace : {Trace::OneObject, Trace::SeveralObjects, Trace::Gaze, Trace::Walk}) {
        if (!only_trace.empty() && only_trace != traceKey(trace)) continue;
        TraceResult r;
        double first_ms = 0;
        const int naive_every = baseline_every > 0 ? baseline_every : spec.objects >= 1000 ? 10 : 1;
        if (!runTrace(s, spec.name, trace, updates, naive_every, options, seed, r, first_ms)) {
          all_equal = false;
          break;
        }
        const double speedup = r.naive.pct(0.99) / std::max(1e-6, r.incremental.pct(0.99));
        std::cout << spec.name << " (" << spec.agents << " agents, " << spec.objects << " objects), "
                  << traceName(trace) << ": engine p50 " << fmt(r.incremental.pct(0.5), 3) << " p99 "
                  << fmt(r.incremental.pct(0.99), 3) << " max " << fmt(r.incremental.max(), 3) << " ms; naive p50 "
                  << fmt(r.naive.pct(0.5), 3) << " p99 " << fmt(r.naive.pct(0.99), 3) << " ms; first full step "
                  << fmt(first_ms, 1) << " ms; facts equal on " << r.checked << " updates\n";
        std::cout << "  pairs evaluated per update:";
        for (const auto& [name, n] : r.evaluations)
          std::cout << " " << name << " " << fmt(double(n) / std::max<std::size_t>(1, r.incremental.samples.size()), 1);
        std::cout << "\n";
        if (trace == Trace::OneObject) one_object[spec.name] = r;
        md << "| " << spec.name << " | " << spec.agents << " / " << spec.objects << " | " << traceName(trace) << " | "
           << fmt(r.incremental.pct(0.5), 3) << " / " << fmt(r.incremental.pct(0.99), 3) << " / "
           << fmt(r.incremental.max(), 3) << " | " << fmt(r.naive.pct(0.5), 3) << " / " << fmt(r.naive.pct(0.99), 3)
           << " / " << fmt(r.naive.max(), 3) << " | " << fmt(speedup, 1) << "x | " << r.checked << " |\n";
      }
      if (!all_equal) break;
      const Ceiling c = rayCeiling(s, seed);
      std::cout << spec.name << ": Embree ceiling on its boxes: " << fmt(c.single_mrays) << " Mrays/s one at a time, "
                << fmt(c.packet_mrays) << " Mrays/s in packets of 16; peak memory so far " << rssKiB() / 1024
                << " MiB\n";
    }
  } catch (const vantage::InputError& e) {
    std::cerr << "vantage-bench: error: " << e.what() << "\n";
    return 2;
  }
  if (!all_equal) return 3;
  if (!urdf.empty()) {
    try {
      const ReachResult r = reachBench(urdf, options, seed, smoke ? 10 : 200);
      reach = r;
      std::cout << "reachability (Panda): " << r.reached << " of " << r.queries << " workspace targets reached; "
                << fmt(r.per_query_us, 1) << " us per query (" << fmt(1e6 / r.per_query_us, 0)
                << " queries/s, each up to 8 IK seeds and FCL checks); an obvious false-: "
                << fmt(r.obvious_false_us, 2) << " us per query\n";
      md << "\nReachability on the Panda: " << r.reached << " of " << r.queries << " workspace targets reached, "
         << fmt(r.per_query_us, 1) << " us per engine query; an obvious `false-` " << fmt(r.obvious_false_us, 2)
         << " us per engine query.\n";
    } catch (const vantage::InputError& e) {
      std::cerr << "vantage-bench: error: " << e.what() << "\n";
      return 2;
    }
  }
  // The targets, each with its status; a scene or measure not run says so.
  std::ostringstream targets;
  auto target = [&](const std::string& what, bool ran, bool met, const std::string& how) {
    targets << "- " << what << ": " << (!ran ? "not run" : met ? "met" : "missed") << (how.empty() ? "" : " (" + how + ")")
            << "\n";
  };
  {
    const auto m = one_object.find("medium");
    const bool ran = m != one_object.end();
    const double p99 = ran ? m->second.incremental.pct(0.99) : 0, naive = ran ? m->second.naive.pct(0.99) : 0;
    target("3 agents / 100 objects, one object moving: p99 at least 10x faster than the naive baseline", ran,
           ran && naive >= 10 * p99, ran ? fmt(naive / p99, 1) + "x" : "");
    target("3 agents / 100 objects, one object moving: p99 under 10 ms", ran, ran && p99 < 10, ran ? fmt(p99, 2) + " ms" : "");
    const double p50 = ran ? m->second.incremental.pct(0.5) : 0, full50 = ran ? m->second.naive.pct(0.5) : 0;
    target("one object moving costs at most 10% of a full recomputation (medium, p50)", ran, ran && p50 <= 0.1 * full50,
           ran ? fmt(100 * p50 / full50, 1) + "%" : "");
    const auto l = one_object.find("large");
    const bool large = l != one_object.end();
    const double full99 = large ? l->second.naive.pct(0.99) : 0;
    target("10 agents / 1000 objects: full recomputation p99 under 100 ms", large, large && full99 < 100,
           large ? fmt(full99, 1) + " ms" : "");
    target("visibility queries reach 50% of the ray ceiling", false, false, "the bench does not measure it yet");
    const double per_s = reach ? 1e6 / reach->per_query_us : 0;
    target("20,000 reachability IK solves a second on the Panda (counted as engine queries)", reach.has_value(),
           per_s >= 20000, reach ? fmt(per_s, 0) + " queries/s" : "");
    target("an obvious false- in under 5 us", reach.has_value(), reach && reach->obvious_false_us < 5,
           reach ? fmt(reach->obvious_false_us, 2) + " us through the engine" : "");
  }
  std::cout << "targets:\n" << targets.str();
  md << "\nTargets:\n\n" << targets.str();
  if (!report.empty()) {
    std::ofstream out(report);
    out << md.str();
    if (!out) {
      std::cerr << "vantage-bench: cannot write " << report << "\n";
      return 2;
    }
  }
  return 0;
}

// The relation contract test: the plugin loaded as the host loads it, run on seeded random
// perception, every promise compared step by step.
#include "vantage/sdk/testing/contract.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <set>
#include <sstream>

#include "loading/plugin_loader.hpp"
#include "vantage/sdk/testing/harness.hpp"

namespace vantage::sdk::testing {
namespace {

// A generator whose numbers are the same on every standard library (the <random>
// distributions are not): SplitMix64.
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed * 0x9E3779B97F4A7C15ull + 1) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * static_cast<double>(next() >> 11) * 0x1.0p-53; }
  int below(int n) { return static_cast<int>(next() % static_cast<std::uint64_t>(n)); }
  bool chance(double p) { return uniform(0, 1) < p; }

 private:
  std::uint64_t state_;
};

std::string text(const MeasureValue& v) {
  std::ostringstream out;
  out.precision(17);
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::vector<std::string>> || std::is_same_v<T, std::vector<double>>) {
          out << "[";
          for (const auto& item : x) out << item << " ";
          out << "]";
        } else {
          out << x;
        }
      },
      v);
  return out.str();
}

std::string key(const Fact& f) { return (f.model.empty() ? "*" : f.model) + "| " + f.subject + " " + f.predicate + " " + f.object; }

std::string withMeasurement(const Fact& f) {
  std::string s = key(f) + " {";
  for (const auto& [name, value] : f.measurement) s += " " + name + "=" + text(value);
  return s + " }";
}

std::set<std::string> keys(const FactSet& facts, bool measurements = false) {
  std::set<std::string> out;
  for (const auto& f : facts.all()) out.insert(measurements ? withMeasurement(f) : key(f));
  return out;
}

// The first few differences of two fact sets, named by which side has them.
std::string difference(const std::set<std::string>& a, const std::string& a_name, const std::set<std::string>& b,
                       const std::string& b_name) {
  std::string out;
  int shown = 0;
  for (const auto& f : a)
    if (!b.count(f) && shown++ < 3) out += "\n    only " + a_name + ": " + f;
  for (const auto& f : b)
    if (!a.count(f) && shown++ < 6) out += "\n    only " + b_name + ": " + f;
  return out;
}

// What the generator knows of an object: enough to place things on and in it.
struct Thing {
  EntitySpec spec;
  Vec3 size;  // of its box, unrotated
  bool present = true;
};

Vec3 sizeOf(const Shape& shape) {
  if (const auto* b = std::get_if<BoxShape>(&shape)) return b->size;
  if (const auto* c = std::get_if<CylinderShape>(&shape)) return {2 * c->radius, 2 * c->radius, c->height};
  if (const auto* s = std::get_if<SphereShape>(&shape)) return Vec3::Constant(2 * s->radius);
  return Vec3::Zero();
}

// Seeded random perception: one scene and the edits of each step, applied alike to every
// harness it drives.
class Perception {
 public:
  explicit Perception(std::uint64_t seed) : random_(seed) {}

  SceneSpec scene() {
    SceneSpec spec;
    furniture("TABLE", {1.6, 0.9, 0.05}, {0, 0, 0.725});
    furniture("SHELF", {0.4, 1.0, 0.04}, {1.7, 0.2, 1.1});
    const int objects = 6 + random_.below(5);
    for (int i = 0; i < objects; ++i) {
      Thing t;
      t.spec.id = "OBJ" + std::to_string(i);
      const int shape = random_.below(4);
      if (i == 0) t.spec.shape = BoxShape{{0.4, 0.35, 0.3}};  // big enough to hold others
      else if (shape == 0) t.spec.shape = CylinderShape{random_.uniform(0.02, 0.06), random_.uniform(0.06, 0.25)};
      else if (shape == 1) t.spec.shape = SphereShape{random_.uniform(0.02, 0.08)};
      else t.spec.shape = BoxShape{{random_.uniform(0.03, 0.3), random_.uniform(0.03, 0.3), random_.uniform(0.02, 0.2)}};
      t.size = sizeOf(t.spec.shape);
      things_.push_back(std::move(t));
      place(things_.size() - 1);
    }
    const int humans = 1 + random_.below(2);
    for (int i = 0; i < humans; ++i) {
      EntitySpec h;
      h.id = "HUMAN" + std::to_string(i);
      h.kind = EntityKind::Human;
      h.agent.height = random_.uniform(1.55, 1.9);
      h.agent.posture = random_.chance(0.3) ? Posture::Sitting : Posture::Standing;
      agents_.push_back(h);
      walk(agents_.size() - 1);
    }
    EntitySpec robot;
    robot.id = "ROBOT";
    robot.kind = EntityKind::Robot;
    agents_.push_back(robot);
    walk(agents_.size() - 1);
    for (const auto& t : things_) spec.entities.push_back(t.spec);
    for (const auto& a : agents_) spec.entities.push_back(a);
    return spec;
  }

  // One step's edits, as calls on every harness.
  void edit(std::vector<HarnessBase*>& harnesses) {
    const int edits = 1 + random_.below(3);
    for (int e = 0; e < edits; ++e) {
      const int what = random_.below(10);
      if (what < 5) {  // an object moves: a nudge, or a new place
        const std::size_t i = 2 + random_.below(static_cast<int>(things_.size()) - 2);
        if (!things_[i].present) continue;
        if (random_.chance(0.5)) {
          things_[i].spec.pose.translation() += Vec3(random_.uniform(-0.05, 0.05), random_.uniform(-0.05, 0.05), 0);
        } else {
          place(i);
        }
        for (auto* h : harnesses) h->move(things_[i].spec.id, things_[i].spec.pose);
      } else if (what < 7) {  // an agent walks or turns
        const std::size_t a = random_.below(static_cast<int>(agents_.size()));
        walk(a);
        for (auto* h : harnesses) h->move(agents_[a].id, agents_[a].pose);
      } else if (what < 8) {  // an agent looks at something, or straight ahead
        const std::size_t a = random_.below(static_cast<int>(agents_.size()));
        std::optional<Vec3> target;
        if (random_.chance(0.8)) target = someObjectCentre();
        for (auto* h : harnesses) h->gaze(agents_[a].id, target);
      } else if (what < 9) {  // a human points, or stops
        const std::size_t a = random_.below(static_cast<int>(agents_.size()));
        if (agents_[a].kind != EntityKind::Human) continue;
        std::optional<Pointing> pointing;
        if (random_.chance(0.7)) pointing = Pointing{random_.chance(0.5) ? "left" : "right", someObjectCentre()};
        for (auto* h : harnesses) h->point(agents_[a].id, pointing);
      } else {  // an object goes, or comes back
        const std::size_t i = 2 + random_.below(static_cast<int>(things_.size()) - 2);
        things_[i].present = !things_[i].present;
        if (things_[i].present) place(i);
        for (auto* h : harnesses) {
          if (things_[i].present) h->add(things_[i].spec);
          else h->remove(things_[i].spec.id);
        }
      }
    }
  }

  // A random (object, agent) or (object, object) pair present now, for on-demand queries.
  std::pair<EntityId, EntityId> pair(ArgumentKind subject, ArgumentKind object) {
    return {pick(subject), pick(object)};
  }

 private:
  void furniture(const EntityId& id, const Vec3& size, const Vec3& at) {
    Thing t;
    t.spec.id = id;
    t.spec.shape = BoxShape{size};
    t.spec.pose = poseAt(at);
    t.spec.movable = false;
    t.size = size;
    things_.push_back(std::move(t));
  }

  // Somewhere objects are found: on a support (furniture or another object), inside the big
  // box, on the floor, or in the air.
  void place(std::size_t i) {
    Thing& t = things_[i];
    const double yaw = random_.chance(0.5) ? 0.0 : random_.uniform(-180, 180);
    const int where = random_.below(10);
    Vec3 at;
    if (where < 5) {
      std::size_t s = random_.below(static_cast<int>(things_.size()));
      if (s == i || !things_[s].present) s = 0;
      const Thing& support = things_[s];
      const Vec3 c = support.spec.pose.translation();
      const double top = c.z() + support.size.z() / 2;
      at = {c.x() + random_.uniform(-0.4, 0.4) * support.size.x(), c.y() + random_.uniform(-0.4, 0.4) * support.size.y(),
            top + t.size.z() / 2 + random_.uniform(-0.01, 0.02)};
    } else if (where < 7 && i > 2 && things_.size() > 2) {
      const Thing& bin = things_[2];
      const Vec3 c = bin.spec.pose.translation();
      at = c + Vec3(random_.uniform(-0.1, 0.1), random_.uniform(-0.1, 0.1), random_.uniform(-0.05, 0.05));
    } else if (where < 9) {
      at = {random_.uniform(-2, 2), random_.uniform(-2, 2), t.size.z() / 2};
    } else {
      at = {random_.uniform(-1.5, 1.5), random_.uniform(-1.5, 1.5), random_.uniform(0.3, 2.0)};
    }
    t.spec.pose = poseAt(at, {0, 0, yaw});
  }

  void walk(std::size_t a) {
    const double bearing = random_.uniform(-M_PI, M_PI);
    const double distance = random_.uniform(0.9, 2.5);
    const Vec3 at(distance * std::cos(bearing), distance * std::sin(bearing), 0);
    const double facing = bearing * 180 / M_PI + 180 + random_.uniform(-60, 60);
    agents_[a].pose = poseAt(at, {0, 0, facing});
  }

  Vec3 someObjectCentre() {
    const Thing& t = things_[random_.below(static_cast<int>(things_.size()))];
    return t.spec.pose.translation();
  }

  EntityId pick(ArgumentKind kind) {
    const bool agent = kind == ArgumentKind::Agent || (kind == ArgumentKind::Entity && random_.chance(0.3));
    if (agent) return agents_[random_.below(static_cast<int>(agents_.size()))].id;
    for (int tries = 0; tries < 20; ++tries) {
      const Thing& t = things_[random_.below(static_cast<int>(things_.size()))];
      if (t.present) return t.spec.id;
    }
    return things_[0].spec.id;
  }

  Random random_;
  std::vector<Thing> things_;
  std::vector<EntitySpec> agents_;
};

class Checker {
 public:
  void broke(const std::string& promise, const std::string& detail) {
    if (count_[promise]++ < 3) broken_.push_back({promise, detail});
  }
  std::vector<BrokenPromise> take() {
    for (auto& b : broken_)
      if (count_[b.promise] > 3) b.detail += " (and " + std::to_string(count_[b.promise] - 3) + " more)";
    return std::move(broken_);
  }
  bool any(const std::string& promise) const { return count_.count(promise) > 0; }

 private:
  std::vector<BrokenPromise> broken_;
  std::map<std::string, int> count_;
};

// What the class says against what the library registered.
std::string descriptorDifference(const RelationDescriptor& a, const RelationDescriptor& b) {
  if (a.version != b.version) return "version " + b.version + ", the class says " + a.version;
  if (a.predicates != b.predicates) return "other predicates than the class declares";
  if (a.trigger != b.trigger || a.cost != b.cost || a.concurrent != b.concurrent) return "another trigger, cost or concurrency";
  if (a.subject != b.subject || a.object != b.object || a.symmetric != b.symmetric) return "other arguments";
  if (a.dependencies.size() != b.dependencies.size()) return "other dependencies";
  if (a.parameters.size() != b.parameters.size()) return "other parameters";
  for (std::size_t i = 0; i < a.parameters.size(); ++i)
    if (a.parameters[i].name != b.parameters[i].name || a.parameters[i].default_value != b.parameters[i].default_value)
      return "parameter '" + b.parameters[i].name + "' differs from the class's '" + a.parameters[i].name + "'";
  return {};
}

// VANTAGE_CONTRACT_SCENES / VANTAGE_CONTRACT_STEPS, when set to a positive number, override
// the options: sanitizer builds run a shorter trace.
int fromEnvironment(const char* name, int fallback) {
  const char* text = std::getenv(name);
  if (!text || !*text) return fallback;
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  return (*end == '\0' && v > 0 && v <= 10000) ? static_cast<int>(v) : fallback;
}

}  // namespace

std::vector<BrokenPromise> checkRelationContract(const std::string& library, const RelationDescriptor& expected,
                                                 const ContractOptions& options) {
  Checker check;
  core::PluginLoader loader;
  loader.loadLibrary(library);
  for (const auto& p : loader.report().problems)
    check.broke("export", p.library + (p.relation.empty() ? "" : " (" + p.relation + ")") + ": " + p.reason);
  const auto it = loader.relations().find(expected.name);
  if (it == loader.relations().end()) {
    std::string names;
    for (const auto& [name, entry] : loader.relations()) names += " " + name;
    check.broke("export", library + " does not register '" + expected.name + "' (it registers:" +
                              (names.empty() ? " nothing" : names) + ")");
    return check.take();
  }
  const core::RelationEntry& entry = it->second;
  if (std::string why = descriptorDifference(expected, entry.descriptor); !why.empty())
    check.broke("export", "the library registers '" + expected.name + "' with " + why);

  const RelationDescriptor& d = entry.descriptor;
  const bool on_demand = d.trigger == Trigger::OnDemand;
  const int scenes = fromEnvironment("VANTAGE_CONTRACT_SCENES", options.scenes);
  const int steps = fromEnvironment("VANTAGE_CONTRACT_STEPS", options.steps);
  for (int n = 0; n < scenes; ++n) {
    const std::string scene_name = "scene " + std::to_string(n) + " (seed " + std::to_string(options.seed) + ")";
    Perception perception(options.seed * 1000 + static_cast<unsigned>(n));
    const SceneSpec scene = perception.scene();
    std::unique_ptr<HarnessBase> one, many;
    try {
      one = std::make_unique<HarnessBase>(d, entry.factory(), scene, options.parameters, 1);
      many = std::make_unique<HarnessBase>(d, entry.factory(), scene, options.parameters, options.threads);
    } catch (const std::exception& e) {
      check.broke("facts", scene_name + ": the relation could not be set up: " + e.what());
      break;
    }
    std::vector<HarnessBase*> both{one.get(), many.get()};
    for (int step = 0; step <= steps; ++step) {
      const std::string at = scene_name + ", step " + std::to_string(step);
      if (step > 0) {
        perception.edit(both);
        one->step();
        many->step();
      }
      if (on_demand) {  // a query's pairs at once, as the engine's ask() evaluates them
        std::vector<std::pair<EntityId, EntityId>> pairs;
        for (int q = 0; q < 4; ++q) {
          auto pair = perception.pair(d.subject, d.object);
          if (pair.first != pair.second && std::find(pairs.begin(), pairs.end(), pair) == pairs.end())
            pairs.push_back(std::move(pair));
        }
        one->query(pairs);
        many->query(pairs);
      }
      const std::set<std::string> incremental = keys(one->facts());
      if (!on_demand) {
        const std::set<std::string> local = keys(one->recomputedLocally());
        const std::set<std::string> all = keys(one->recomputed());
        if (local != incremental)
          check.broke("incremental", at + ": the incremental state differs from a recomputation" +
                                         difference(incremental, "incremental", local, "recomputed"));
        if (all != local)
          check.broke("locality", at + ": pairs outside the declared locality state facts" +
                                      difference(all, "every pair", local, "local pairs"));
        if (keys(one->recomputed()) != all)
          check.broke("determinism", at + ": two recomputations of the same scene differ");
      }
      const auto with = keys(one->facts(), true), threaded = keys(many->facts(), true);
      if (with != threaded)
        check.broke("threads", at + ": " + std::to_string(options.threads) + " threads state other facts than one" +
                                   difference(with, "1 thread", threaded, std::to_string(options.threads) + " threads"));
    }
    for (const auto& v : one->auditViolations()) {
      const bool read = v.find("without declaring it") != std::string::npos;
      check.broke(read ? "dependencies" : "facts", scene_name + ": " + v);
    }
    for (const auto& v : many->auditViolations()) check.broke("facts", scene_name + " on threads: " + v);
  }
  return check.take();
}

}  // namespace vantage::sdk::testing
